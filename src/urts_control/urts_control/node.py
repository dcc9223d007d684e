"""controller: the per-agent tracking controller node (paper Section IV), a thin rclpy shell over core/.

One per agent, in its namespace (/team_<j>/uav or /team_<j>/biped_<i>):

* subscribes ``reference`` (UAV trajectory_msgs/MultiDOFJointTrajectory, biped trajectory_msgs/JointTrajectory
  with q, q', q'') and ``measurement`` (UAV nav_msgs/Odometry, biped sensor_msgs/JointState; faulted by the sim);
* answers every measurement at once with ``command`` (urts_interfaces/ActuatorCommand) whose header.stamp echoes
  the measurement's stamp t_k -- the sim steps in lockstep when every controller has answered -- plus
  ``fault_estimate`` and ``controller_status``.

The agent's model parameters, the control period and the lockstep watchdog come from the scenario (parameter
``scenario_file``, the sim's own source), so the controller's feedback linearization uses the simulated robot's
numbers. The parameters, their defaults (the agent kind's) and ranges are core.deployment's. Gains are synthesised
at start-up from the parameters and cached on disk by a hash of the design spec ($URTS_CACHE_DIR/gains, default
~/.cache/urts/gains), so a restart is instant. A spec that cannot work (unobservable fault channels, infeasible
LMIs, a control period too long for the gains, an agent the scenario does not have) is refused at start-up with
the cause on stderr, exit code 2.

What each measurement is answered with (the hold before a reference, the safe answer to a value that is not
finite) is core.control_loops' policy; see docs/control_node.md.

Biped actuation (scenario ``control.biped_actuation``, docs/sim.md): with ``torque`` the biped runs the H-infinity
controller like the UAV and answers with joint torques (``effort``). With ``servo`` (the default) each measurement
t_k is answered with joint position targets for t_k+1 (``positions``), which the joints' position servos in the sim
track: the reference q_r(t_k+1) (status mode "servo", no synthesis, no fault estimate), or with
``servo_outer_loop:=true`` that plus the correction of the H-infinity FTC running as the servos' outer loop
(core.servo_outer_loop: eq. (21) with M = I, H = 0, y = [int e; e]; status mode ``mode``). The UAV always runs
the H-infinity controller.
"""

from __future__ import annotations

import sys
import time

from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from urts_common import conversions as cv
from urts_common import topics
from urts_common.lean_node import LeanNode
from urts_common.node_main import run_node
from urts_common.parameters import declare_dataclass
from urts_common.periods import on_grid
from urts_common.rejections import InputRejections
from urts_common.robots import BIPED_JOINT_NAMES, UAV_COMMAND_NAMES
from urts_common.stamp_sync import StampSync
from urts_interfaces.msg import (
    ActuatorCommand,
    ContactState,
    ControllerStatus,
    FaultEstimate,
    StepAdjustment,
    StepAdjustmentResult,
)

from .conversions import make_controller_status, make_fault_estimate, uav_state_from_odometry
from .core.control_loops import LoopAnswer
from .core.deployment import ControllerParams, ControllerTarget, build_loop
from .core.landing_exchange import LandingExchange
from .core.missed_periods import MissedPeriods

UAV_ACTUATOR_CHANNELS = ("force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z")


class ControllerNode(LeanNode):
    def __init__(self, **node_kwargs):
        super().__init__("controller", **node_kwargs)
        namespace = self.get_namespace()
        target = declare_dataclass(self, ControllerTarget)
        kind = target.kind(namespace)
        values = declare_dataclass(self, ControllerParams, defaults=ControllerParams.for_kind(kind))
        agent, physics, control = target.scenario_agent(namespace, kind)
        self.kind = kind
        self.period = physics.control_period
        self.period_ns, self.status_period = round(self.period * 1e9), values.status_period
        self.mode = values.mode
        # an invalid reference or measurement leaves the reference and the loop's state as they were: the UAV goes on
        # tracking (or hovering at the end of) its last reference, the biped holding its last posture
        self.rejections = InputRejections(self)
        self.servo = kind == "biped" and control.biped_actuation == "servo"
        self.last_command = None
        self.missed = MissedPeriods(self.period, physics.watchdog_s)
        qos = topics.qos_profiles()
        self.command_pub = self.create_publisher(ActuatorCommand, topics.COMMAND, qos["lockstep"])
        self.status_pub = self.create_publisher(ControllerStatus, topics.CONTROLLER_STATUS, qos["sensor"])
        self.reference_lockstep = self.servo and values.reference_lockstep
        self.waiting = None  # reference lockstep: the inputs of a period the reference does not reach yet
        self.landings = self.request_pub = None  # a servo biped's step adjustment (core.landing_exchange)
        balance, watch = self._servo_inputs(agent.params, values) if self.servo else (None, None)
        started = time.perf_counter()
        deployed = build_loop(kind, values, agent, self.period, self.servo, balance, watch)
        self.loop, self.design, self.sensor_channels = deployed.loop, deployed.design, deployed.sensor_channels
        if self.design is None:
            self.get_logger().info(
                f"biped servo actuation: joint position targets q_r from the reference"
                f"{' through the balance stabilizer' if balance else ''}, no H-infinity "
                f"synthesis, period {self.period * 1e3:g} ms"
            )
        else:
            self.get_logger().info(
                f"{kind} {self.mode} controller ready: N = {self.design.aug.n_states} states, "
                f"rho = {self.design.rho:.4g}, verified H-inf norm {self.design.hinf_norm:.4g}, {self.design.method} "
                f"gains {'from cache' if self.design.from_cache else 'synthesised'} in "
                f"{time.perf_counter() - started:.2f} s, period {self.period * 1e3:g} ms"
                f"{', outer loop of the joint servos' if self.servo else ''}"
            )
            self.fault_pub = self.create_publisher(FaultEstimate, topics.FAULT_ESTIMATE, qos["sensor"])
        if kind == "uav":
            self._subscribe(MultiDOFJointTrajectory, topics.REFERENCE, self._on_uav_reference)
            self._subscribe(Odometry, topics.MEASUREMENT, self._on_uav_measurement)
        else:
            self._subscribe(JointTrajectory, topics.REFERENCE, self._on_joint_reference)
            if not self.servo:
                self._subscribe(JointState, topics.MEASUREMENT, self._on_joint_measurement)

    def _subscribe(self, kind, topic: str, handler) -> None:
        """A lockstep input, whose messages that cannot be read are rejected (logged) before ``handler``."""
        self.create_subscription(kind, topic, self.rejections.guard(topic, handler), topics.qos_profiles()["lockstep"])

    def _servo_inputs(self, robot, values: ControllerParams):
        """A servo biped answers t_k once it has every input stamped t_k: the joints, and for the stabilizer
        the pelvis pose (odom, the sim's ground truth: the paper's Assumption 2.1) and the contact sensor.
        Returns (the stabilizer or None, its step adjustment's LandingWatch or None)."""
        stabilized = values.stabilizer
        self.servo_sync = StampSync(("joints", "odom", "contact") if stabilized else ("joints",))
        balance = watch = None
        if stabilized:
            from urts_motion.core.stabilizer import BalanceStabilizer
            from urts_motion.core.step_adjustment import LandingWatch
            from urts_motion.core.walking import WalkingModel

            balance = BalanceStabilizer.for_walking(WalkingModel(robot=robot))
            self._subscribe(Odometry, topics.ODOM, lambda m: self._on_servo_input("odom", m, None))
            self._subscribe(ContactState, topics.CONTACT, lambda m: self._on_servo_input("contact", m, None))
            if values.step_adjustment:
                watch = LandingWatch(balance.body, balance.omega)
                self.landings = LandingExchange()
                qos = topics.qos_profiles()["lockstep"]
                self.request_pub = self.create_publisher(StepAdjustment, topics.STEP_ADJUSTMENT_REQUEST, qos)
                self._subscribe(StepAdjustmentResult, topics.STEP_ADJUSTMENT_RESULT, self._on_landing_reply)
        self._subscribe(JointState, topics.MEASUREMENT, lambda m, info: self._on_servo_input("joints", m, info))
        return balance, watch

    def _on_servo_input(self, stream: str, msg, info) -> None:
        inputs = self.servo_sync.add(stream, cv.stamp_ns(msg.header.stamp), (msg, info))
        if inputs is None:
            return
        self.waiting = inputs
        self._answer_when_referenced()

    def _answer_when_referenced(self) -> None:
        """Answer the waiting period, unless the reference lockstep wants a reference that reaches t_k + T, or a
        step adjustment's reply has not come (core.landing_exchange)."""
        if self.waiting is None:
            return
        if self.landings is not None:
            blocked, warning = self.landings.waiting(time.monotonic())
            if warning:
                self.get_logger().warning(warning)
            if blocked:
                return
        if self.reference_lockstep and not self.loop.reaches(
            cv.stamp_ns(self.waiting["joints"][0].header.stamp) * 1e-9
        ):
            return
        inputs, self.waiting = self.waiting, None
        if self._answered_before(inputs["joints"][0]):
            return
        self._on_servo_measurement(*inputs["joints"], inputs.get("odom", (None,))[0], inputs.get("contact", (None,))[0])

    # ---------------------------------------------------------- references

    def _on_uav_reference(self, msg: MultiDOFJointTrajectory) -> None:
        self.loop.set_reference(*cv.uav_trajectory_to_arrays(msg))

    def _on_joint_reference(self, msg: JointTrajectory) -> None:
        reference = cv.joint_trajectory_to_arrays(msg, BIPED_JOINT_NAMES)
        if self.servo and self.landings is not None and self.landings.stale(float(reference[0][-1])):
            return
        self.loop.reference = reference
        if self.servo:
            self._answer_when_referenced()

    def _on_landing_reply(self, msg: StepAdjustmentResult) -> None:
        reference = cv.joint_trajectory_to_arrays(msg.reference, BIPED_JOINT_NAMES) if msg.moved else None
        if not self.landings.replied(cv.stamp_ns(msg.header.stamp), None if reference is None else reference[0][-1]):
            return
        if reference is not None:
            self.loop.reference = reference
        self._answer_when_referenced()

    # ---------------------------------------------------------- measurements -> command

    def _on_uav_measurement(self, msg: Odometry, info: dict) -> None:
        if self._answered_before(msg):
            return
        started = time.perf_counter()
        t, pose, rates = uav_state_from_odometry(msg)
        answer = self.loop.step(t, pose, rates)
        self._answer(msg, t, UAV_COMMAND_NAMES, answer, info, started)

    def _joint_state(self, msg: JointState):
        """(t, q, q') in BIPED_JOINT_NAMES order, or None (logged) for a message that lacks a joint."""
        try:
            # a value that is not finite is the loop's to answer (core.control_loops): no rejection
            return cv.joint_state_to_arrays(msg, BIPED_JOINT_NAMES, finite=False)[:3]
        except cv.InvalidMessage as exc:
            self.rejections.reject(topics.MEASUREMENT, str(exc))
            return None

    def _on_joint_measurement(self, msg: JointState, info: dict) -> None:
        if self._answered_before(msg):
            return
        started = time.perf_counter()
        state = self._joint_state(msg)
        if state is not None:
            self._answer(msg, state[0], BIPED_JOINT_NAMES, self.loop.step(*state), info, started)

    def _on_servo_measurement(self, msg: JointState, info: dict, odom=None, contact=None) -> None:
        """Servo actuation: the joint position targets for t_k+1 (core.control_loops.ServoLoop)."""
        started = time.perf_counter()
        state = self._joint_state(msg)
        if state is None:
            return
        pelvis = zmp = None
        if odom is not None:
            _, position, orientation, _, _ = cv.odometry_to_arrays(odom, finite=False)  # NaN: the loop holds
            pelvis = (position, orientation)
        if contact is not None and contact.zmp_valid:
            zmp = cv.point_to_array(contact.zmp)
        self._answer(msg, state[0], BIPED_JOINT_NAMES, self.loop.step(*state, pelvis, zmp), info, started)

    def _answer(self, msg, t: float, names, answer: LoopAnswer, info: dict, started: float) -> None:
        """Publish the loop's answer to the measurement of t_k, count the periods not answered in time, report."""
        if answer.warning:
            self.get_logger().error(answer.warning, throttle_duration_sec=5.0)
        if answer.command is None:
            return
        if self.servo:
            command = cv.make_command(msg.header.stamp, names, positions=answer.command)
        else:
            command = cv.make_command(msg.header.stamp, names, effort=answer.command)
        self.last_command = command
        self.command_pub.publish(command)
        request = answer.landing_request
        if request is not None and self.request_pub.get_subscription_count() > 0:
            self.landings.sent(cv.stamp_ns(msg.header.stamp), time.monotonic())
            self.request_pub.publish(
                cv.make_step_adjustment(msg.header.stamp, request.landing_time, t + self.period, request.move)
            )
        missed_steps = self.missed.answered(t, time.time_ns() - info["source_timestamp"])
        if not on_grid(cv.stamp_ns(msg.header.stamp), self.period_ns, self.status_period):
            return
        if answer.step is not None:
            actuators = UAV_ACTUATOR_CHANNELS if self.kind == "uav" else BIPED_JOINT_NAMES
            step = answer.step
            self.fault_pub.publish(
                make_fault_estimate(
                    msg.header.stamp, actuators, step.actuator_fault, self.sensor_channels, step.sensor_fault
                )
            )
        designed = self.design is not None and answer.mode != "servo"
        self.status_pub.publish(
            make_controller_status(
                msg.header.stamp,
                answer.mode,
                self.design.rho if designed else float("nan"),
                self.design.hinf_norm if designed else float("nan"),
                answer.residual,
                answer.tracking_error,
                answer.saturated(len(names)),
                missed_steps,
                (time.perf_counter() - started) * 1e3,
            )
        )

    def _answered_before(self, msg) -> bool:
        """A measurement of a period already answered (the sim re-publishes t_0 until every controller has
        answered): the same answer again, and no second step of the controller's state, so that how long the
        others took to start does not change the run."""
        if self.last_command is None or self.last_command.header.stamp != msg.header.stamp:
            return False
        self.command_pub.publish(self.last_command)
        return True


def main(args=None) -> int:
    return run_node(ControllerNode, "controller", args)


if __name__ == "__main__":
    sys.exit(main())
