"""controller: the per-agent tracking controller node (paper Section IV), a thin rclpy shell over core/.

One per agent, in its namespace (/team_<j>/uav or /team_<j>/biped_<i>):

* subscribes ``reference`` (UAV trajectory_msgs/MultiDOFJointTrajectory,
  biped trajectory_msgs/JointTrajectory with q, q', q'') and ``measurement``
  (UAV nav_msgs/Odometry, biped sensor_msgs/JointState; faulted by the sim);
* answers every measurement at once with ``command``
  (urts_interfaces/ActuatorCommand) whose header.stamp echoes the
  measurement's stamp t_k -- the sim steps in lockstep when every controller
  has answered -- plus ``fault_estimate`` and ``controller_status``.

The agent's model parameters, the control period and the lockstep watchdog
come from the scenario (parameter ``scenario_file``, the sim's own source),
so the controller's feedback linearization uses the simulated robot's
numbers. Gains are synthesised at start-up from the parameters and cached on
disk by a hash of the design spec ($URTS_CACHE_DIR/gains, default
~/.cache/urts/gains), so a restart is instant. A spec that cannot work
(unobservable fault channels, infeasible LMIs, a control period too long for
the gains, an agent the scenario does not have) is refused at start-up with
the cause on stderr, exit code 2.

Before the first reference (status mode "hold"): a UAV that is on the
ground stays there with zero thrust and torques; one that is airborne hovers
at its first measured position and yaw; a biped holds its first measured
joint posture. A landed UAV whose reference rests on the ground (before its
take-off, after its landing) also keeps its motors off. See
docs/control_node.md.

Biped actuation (scenario ``control.biped_actuation``, docs/sim.md): with
``torque`` the biped runs the H-infinity controller like the UAV and answers
with joint torques (``effort``). With ``servo`` (the default) each
measurement t_k is answered with joint position targets for t_k+1
(``positions``), which the joints' position servos in the sim track: the
reference q_r(t_k+1) (status mode "servo", no synthesis, no fault
estimate), or with ``servo_outer_loop:=true`` that plus the correction of
the H-infinity FTC running as the servos' outer loop (core.servo_outer_loop:
eq. (21) with M = I, H = 0, y = [int e; e]; status mode ``mode``, fault
estimates in rad/s^2). Before any reference, the first measured posture. The UAV always runs the H-infinity controller.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace

import numpy as np
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from urts_common import conversions as cv
from urts_common import topics
from urts_common.frames import euler_from_quaternion, nearest_branch
from urts_common.node_main import run_node
from urts_common.rejections import InputRejections
from urts_common.robots import BIPED_JOINT_NAMES, UAV_COMMAND_NAMES
from urts_common.stamp_sync import StampSync
from urts_common.urdf import QUAD_LANDING_HEIGHT
from urts_interfaces.msg import ActuatorCommand, ContactState, ControllerStatus, FaultEstimate

from .conversions import make_controller_status, make_fault_estimate, uav_state_from_odometry
from .core.agents import BipedModel, UavModel
from .core.controller import (
    SAME_INSTANT_S,
    JointTrackingController,
    UavTrackingController,
    check_sampled_loop,
    design_gains,
    sample_reference,
    yaw_on_branch,
)
from .core.deployment import (
    ALL_MEASUREMENTS,
    PARAMETERS,
    SERVO_MEASUREMENTS,
    ControllerConfigError,
    default_parameters,
    design_spec,
    scenario_agent,
)
from .core.servo_outer_loop import ServoOuterLoop
from .core.velocity_integral import INTEGRAL_SOURCES, VelocityIntegralSensor

UAV_ACTUATOR_CHANNELS = ("force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z")
#: A UAV whose measured CoM height is below this at start-up is landed (its CoM rests at QUAD_LANDING_HEIGHT).
LANDED_HEIGHT = QUAD_LANDING_HEIGHT + 0.05


def _descriptor(text: str, limits) -> ParameterDescriptor:
    """A read-only parameter (they fix the gains at start-up) with its range, if it has one."""
    ranges = {}
    if limits is not None and limits.integer:
        ranges["integer_range"] = [IntegerRange(from_value=int(limits.low), to_value=int(limits.high), step=1)]
    elif limits is not None:
        ranges["floating_point_range"] = [
            FloatingPointRange(from_value=float(limits.low), to_value=float(limits.high), step=0.0)
        ]
    return ParameterDescriptor(description=text, read_only=True, **ranges)


class ControllerNode(Node):
    def __init__(self, **node_kwargs):
        super().__init__("controller", **node_kwargs)

        def declare(name, default=None):
            descriptor = _descriptor(*PARAMETERS[name][1:])
            return self.declare_parameter(name, PARAMETERS[name][0] if default is None else default, descriptor).value

        namespace = self.get_namespace()
        kind = declare("agent_kind")
        if not kind:
            try:
                kind = topics.parse_namespace(namespace)[2]
            except ValueError as exc:
                raise ControllerConfigError(f"agent_kind: empty and {exc}") from exc
        if kind not in ("uav", "biped"):
            raise ControllerConfigError(f"agent_kind: must be uav or biped, got {kind!r}")
        defaults = default_parameters(kind)
        values = {name: declare(name, defaults[name]) for name in PARAMETERS if name != "agent_kind"}
        agent, physics, control = scenario_agent(values["scenario_file"], namespace)
        if agent.kind != kind:
            raise ControllerConfigError(
                f"agent_kind: {kind} controller for {namespace}, which the scenario has as a {agent.kind}"
            )
        self.kind = kind
        self.period = physics.control_period
        self.watchdog_s = physics.watchdog_s
        self.mode = values["mode"]
        # an invalid reference or measurement leaves the reference and the loop's state as they were: the UAV goes on
        # tracking (or hovering at the end of) its last reference, the biped holding its last posture
        self.rejections = InputRejections(self)
        self.servo = kind == "biped" and control.biped_actuation == "servo"
        self.reference = None  # (times, r, r', r'') from the latest reference message
        self.hold = None  # what is held until a reference arrives (see the module docstring)
        self.measured_yaw = None  # UAV: the measured yaw, unwrapped along the run
        self.last_stamp = None
        self.last_command = None
        self.missed_steps = 0
        qos = topics.qos_profiles()
        self.command_pub = self.create_publisher(ActuatorCommand, topics.COMMAND, qos["lockstep"])
        self.status_pub = self.create_publisher(ControllerStatus, topics.CONTROLLER_STATUS, qos["sensor"])
        self.outer_loop = None  # servo actuation: the FTC over the joint servos (core.servo_outer_loop)
        self.balance = None  # servo actuation: the balance stabilizer on the reference (urts_motion)
        self.reference_lockstep = self.servo and values["reference_lockstep"]
        self.waiting = None  # reference lockstep: the inputs of a period the reference does not reach yet
        if self.servo:
            self._servo_inputs(agent.params, values["stabilizer"], qos)
        if self.servo and not values["servo_outer_loop"]:
            self.get_logger().info(
                f"biped servo actuation: joint position targets q_r from the reference"
                f"{' through the balance stabilizer' if self.balance else ''}, no H-infinity "
                f"synthesis, period {self.period * 1e3:g} ms"
            )
            self.create_subscription(
                JointTrajectory,
                topics.REFERENCE,
                self.rejections.guard(topics.REFERENCE, self._on_joint_reference),
                qos["lockstep"],
            )
            return
        if values["integral_source"] not in INTEGRAL_SOURCES:
            raise ControllerConfigError(
                f"integral_source: must be one of {INTEGRAL_SOURCES}, got {values['integral_source']!r}"
            )
        self.integral_sensor = VelocityIntegralSensor() if values["integral_source"] == "velocity" else None
        spec, self.sensor_channels = design_spec(kind, values, SERVO_MEASUREMENTS if self.servo else ALL_MEASUREMENTS)
        started = time.perf_counter()
        try:
            self.design = design_gains(spec)
            check_sampled_loop(self.design, self.period)
            if kind == "uav":
                self.controller = UavTrackingController(
                    UavModel(agent.params, values["rotational_model"]),
                    self.design,
                    self.period,
                    values["feedforward"],
                    float(values["attitude_bandwidth"]),
                )
            elif self.servo:
                self.outer_loop = ServoOuterLoop(self.design, self.period)
                self.controller = self.outer_loop.controller
            else:
                self.controller = JointTrackingController(
                    BipedModel(agent.params),
                    self.design,
                    self.period,
                    agent.params.joint_effort * 2,
                    values["feedforward"],
                )
        except (ValueError, RuntimeError) as exc:  # RuntimeError: core.synthesis.SynthesisVerificationError
            raise ControllerConfigError(f"{namespace}: controller design: {exc}") from exc
        self.get_logger().info(
            f"{kind} {self.mode} controller ready: N = {self.design.aug.n_states} states, rho = {self.design.rho:.4g}, "
            f"verified H-inf norm {self.design.hinf_norm:.4g}, {self.design.method} gains "
            f"{'from cache' if self.design.from_cache else 'synthesised'} in {time.perf_counter() - started:.2f} s, "
            f"period {self.period * 1e3:g} ms{', outer loop of the joint servos' if self.servo else ''}"
        )

        if kind == "uav":
            self.create_subscription(
                MultiDOFJointTrajectory,
                topics.REFERENCE,
                self.rejections.guard(topics.REFERENCE, self._on_uav_reference),
                qos["lockstep"],
            )
            self.create_subscription(
                Odometry,
                topics.MEASUREMENT,
                self.rejections.guard(topics.MEASUREMENT, self._on_uav_measurement),
                qos["lockstep"],
            )
        else:
            self.create_subscription(
                JointTrajectory,
                topics.REFERENCE,
                self.rejections.guard(topics.REFERENCE, self._on_joint_reference),
                qos["lockstep"],
            )
            if not self.servo:
                self.create_subscription(
                    JointState,
                    topics.MEASUREMENT,
                    self.rejections.guard(topics.MEASUREMENT, self._on_joint_measurement),
                    qos["lockstep"],
                )
        self.fault_pub = self.create_publisher(FaultEstimate, topics.FAULT_ESTIMATE, qos["sensor"])

    def _servo_inputs(self, robot, stabilized: bool, qos) -> None:
        """A servo biped answers t_k once it has every input stamped t_k: the joints, and for the stabilizer
        the pelvis pose (odom, the sim's ground truth: the paper's Assumption 2.1) and the contact sensor."""
        streams = ("joints", "odom", "contact") if stabilized else ("joints",)
        self.servo_sync = StampSync(streams)
        if stabilized:
            from urts_motion.core.stabilizer import BalanceStabilizer
            from urts_motion.core.walking import WalkingModel

            self.balance = BalanceStabilizer.for_walking(WalkingModel(robot=robot))
            self.create_subscription(
                Odometry,
                topics.ODOM,
                self.rejections.guard(topics.ODOM, lambda m: self._on_servo_input("odom", m, None)),
                qos["lockstep"],
            )
            self.create_subscription(
                ContactState,
                topics.CONTACT,
                self.rejections.guard(topics.CONTACT, lambda m: self._on_servo_input("contact", m, None)),
                qos["lockstep"],
            )
        self.create_subscription(
            JointState,
            topics.MEASUREMENT,
            self.rejections.guard(topics.MEASUREMENT, lambda m, info: self._on_servo_input("joints", m, info)),
            qos["lockstep"],
        )

    def _on_servo_input(self, stream: str, msg, info) -> None:
        inputs = self.servo_sync.add(stream, cv.stamp_ns(msg.header.stamp), (msg, info))
        if inputs is None:
            return
        self.waiting = inputs
        self._answer_when_referenced()

    def _answer_when_referenced(self) -> None:
        """Answer the waiting period, unless the reference lockstep wants a reference that reaches t_k + T."""
        if self.waiting is None:
            return
        if self.reference_lockstep:
            t = cv.stamp_ns(self.waiting["joints"][0].header.stamp) * 1e-9
            if self.reference is None or self.reference[0][-1] < t + self.period - SAME_INSTANT_S:
                return
        inputs, self.waiting = self.waiting, None
        if self._answered_before(inputs["joints"][0]):
            return
        self._on_servo_measurement(*inputs["joints"], inputs.get("odom", (None,))[0], inputs.get("contact", (None,))[0])

    # ---------------------------------------------------------- references

    def _on_uav_reference(self, msg: MultiDOFJointTrajectory) -> None:
        times, position, yaw, velocity, yaw_rate, acceleration, yaw_acc = cv.uav_trajectory_to_arrays(msg)
        # The message carries yaw as a quaternion, i.e. wrapped. The integral of the yaw error (eq. (9))
        # runs on the unwrapped measured yaw, so each window goes on the branch the vehicle is on:
        # otherwise a window that starts past +-pi (a look-around) is off by 2 pi and winds the integral up.
        yaw = np.unwrap(yaw) if self.measured_yaw is None else yaw_on_branch(yaw, self.measured_yaw)
        self.reference = (
            times,
            np.column_stack((position, yaw)),
            np.column_stack((velocity, yaw_rate)),
            np.column_stack((acceleration, yaw_acc)),
        )

    def _on_joint_reference(self, msg: JointTrajectory) -> None:
        self.reference = cv.joint_trajectory_to_arrays(msg, BIPED_JOINT_NAMES)
        if self.servo:
            self._answer_when_referenced()

    # ---------------------------------------------------------- measurements -> command

    def _on_uav_measurement(self, msg: Odometry, info: dict) -> None:
        if self._answered_before(msg):
            return
        started = time.perf_counter()
        t, pose, rates = uav_state_from_odometry(msg)
        self.measured_yaw = pose[5] if self.measured_yaw is None else float(nearest_branch(pose[5], self.measured_yaw))
        integral = self._measured_integral(t, pose, rates)
        landed = pose[2] < LANDED_HEIGHT
        if self.reference is None:
            if self.hold is None:
                self.hold = ("landed", None) if landed else ("hover", pose[[0, 1, 2, 5]])
            r, rd, rdd, mode = self.hold[1], np.zeros(4), np.zeros(4), "hold"
            on_ground = self.hold[0] == "landed"
        else:
            (r, rd, rdd), mode = sample_reference(*self.reference, t), self.mode
            # before a take-off (or after a landing) the reference rests on the ground: motors off, so that
            # the ground's support is not learnt as an actuator fault while the UAV sits there
            on_ground = landed and r[2] < LANDED_HEIGHT and rd[2] <= 0.0
        if on_ground:
            self.controller.reset()
            self._answer(msg.header.stamp, t, UAV_COMMAND_NAMES, np.zeros(4), info)
            self._publish_status(msg.header.stamp, "hold", 0.0, np.zeros(4, dtype=bool), started)
            return
        out = self.controller.step(pose, rates, r[:3], rd[:3], rdd[:3], r[3], rd[3], rdd[3], integral)
        self._answer(msg.header.stamp, t, UAV_COMMAND_NAMES, self._finite_command(out), info)
        self._publish_estimates(msg.header.stamp, UAV_ACTUATOR_CHANNELS, out, mode, started)

    def _joint_state(self, msg: JointState):
        """(t, q, q') in BIPED_JOINT_NAMES order, or None (logged) for a message that lacks a joint."""
        try:
            # a value that is not finite is the servo path's to answer (it holds the last targets): no rejection
            return cv.joint_state_to_arrays(msg, BIPED_JOINT_NAMES, finite=False)[:3]
        except cv.InvalidMessage as exc:
            self.rejections.reject(topics.MEASUREMENT, str(exc))
            return None

    def _joint_reference(self, t: float):
        """((r, r', r'') at t, status mode): the latest joint reference, or the held posture at rest before one."""
        if self.reference is None:
            return (self.hold[1], np.zeros(12), np.zeros(12)), "hold"
        return sample_reference(*self.reference, t), self.mode

    def _on_joint_measurement(self, msg: JointState, info: dict) -> None:
        if self._answered_before(msg):
            return
        started = time.perf_counter()
        state = self._joint_state(msg)
        if state is None:
            return
        t, q, qd = state
        if self.hold is None:
            self.hold = ("posture", q.copy())
        (r, rd, rdd), mode = self._joint_reference(t)
        integral = self._measured_integral(t, q, qd)
        out = self.controller.step(q, qd, r, rd, rdd, integral)
        self._answer(msg.header.stamp, t, BIPED_JOINT_NAMES, self._finite_command(out), info)
        self._publish_estimates(msg.header.stamp, BIPED_JOINT_NAMES, out, mode, started)

    def _on_servo_measurement(self, msg: JointState, info: dict, odom=None, contact=None) -> None:
        """Servo actuation: answer t_k with the joint position targets for t_k+1.

        The sim ramps each servo's target from the last command to this one over
        the period, so this command is where the target must be at its end:
        q_r(t_k + T) shifted by the balance stabilizer (computed at t_k, from
        the measurement and q_r(t_k); it shifts the reference of both instants
        alike), plus the outer loop's correction c(t_k + T)
        when the FTC runs (before any reference: the first measured posture). A
        non-finite measurement or reference is not passed on: the last targets
        are sent again and the outer loop and the stabilizer restart.
        """
        started = time.perf_counter()
        state = self._joint_state(msg)
        if state is None:
            return
        t, q, qd = state
        if self.hold is None:
            if not np.isfinite(q).all():
                self.get_logger().error(
                    "non-finite first measurement: no posture to hold yet, no answer", throttle_duration_sec=5.0
                )
                return
            self.hold = ("posture", q.copy())
            self.servo_targets = self.hold[1]
        (r, rd, rdd), mode = self._joint_reference(t)
        ahead = self._joint_reference(t + self.period)[0][0]
        if self.balance is not None and mode != "hold" and np.isfinite(np.concatenate((q, r, ahead))).all():
            # the stabilizer compares the measured body of t_k with the reference of t_k: given q_r(t_k + T)
            # instead, it read the next 10 ms of planned motion as an error, and the walk's heading wandered by
            # 25 deg in 4 m (docs/decisions.md)
            shift = self._balance(r, q, odom, contact) - r
            ahead, r = ahead + shift, r + shift
        out, target = None, ahead
        if self.outer_loop is not None and np.isfinite(np.concatenate((q, qd, r, rd, rdd))).all():
            out = self.outer_loop.step(q, qd, r, rd, rdd)
            target = ahead + self.outer_loop.correction_at(self.period)[0]
        if not np.isfinite(target).all():
            self.get_logger().error(
                "non-finite measurement or reference: holding the last targets", throttle_duration_sec=5.0
            )
            target, out = self.servo_targets, None
            if self.outer_loop is not None:
                self.outer_loop.reset()
            if self.balance is not None:
                self.balance.reset()
        self.servo_targets = target
        self._publish_command(cv.make_command(msg.header.stamp, BIPED_JOINT_NAMES, positions=target))
        self._count_missed(t, info)
        if out is not None:
            # the actuator channels are the servo targets (rad): the estimate of an offset on them is the
            # correction the loop has absorbed, not f1 (rad/s^2, nonzero only while it moves; core.servo_outer_loop)
            out = replace(out, actuator_fault=self.outer_loop.target_offset_estimate())
            self._publish_estimates(msg.header.stamp, BIPED_JOINT_NAMES, out, mode, started)
            return
        error = target - q
        self.status_pub.publish(
            make_controller_status(
                msg.header.stamp,
                "servo",
                float("nan"),
                float("nan"),
                float("nan"),
                float(np.linalg.norm(error)) if np.isfinite(error).all() else float("nan"),
                np.zeros(12, dtype=bool),
                self.missed_steps,
                (time.perf_counter() - started) * 1e3,
            )
        )

    def _balance(self, q_ref, q, odom: Odometry, contact: ContactState) -> np.ndarray:
        """The stabilized joint targets for ``q_ref`` (urts_motion.core.stabilizer)."""
        from urts_motion.core.stabilizer import relative_to_pelvis

        _, position, orientation, _, _ = cv.odometry_to_arrays(odom, finite=False)  # NaN: the caller holds
        roll, pitch, yaw = euler_from_quaternion(orientation)
        zmp = relative_to_pelvis(cv.point_to_array(contact.zmp), position, yaw) if contact.zmp_valid else None
        return self.balance.step(q_ref, q, (roll, pitch), zmp).q

    def _finite_command(self, out) -> np.ndarray:
        """The command, or zeros and a reset controller when it is not finite (a NaN measurement, a divergence)."""
        if np.isfinite(out.command).all():
            return out.command
        self.get_logger().error(
            "non-finite command (non-finite measurement or diverged loop): controller reset, zero command",
            throttle_duration_sec=5.0,
        )
        self.controller.reset()
        if self.integral_sensor is not None:
            self.integral_sensor.reset()  # restart int x from the next measured pose
            self.measured_yaw = None  # and the yaw branch with it
        return np.zeros_like(out.command)

    def _measured_integral(self, t, position, velocity):
        """int x for eq. (9), or None: the controller then integrates the measured position error."""
        return None if self.integral_sensor is None else self.integral_sensor.update(t, position, velocity)

    def _answer(self, stamp, t, names, command, info: dict) -> None:
        """Publish the command for t_k and count the periods this controller did not answer in time.

        ``info`` is rclpy's message info: its source_timestamp (wall ns at the sim's publish) tells whether
        this answer comes after the sim's watchdog has already closed t_k.
        """
        self._publish_command(cv.make_command(stamp, names, effort=command))
        self._count_missed(t, info)

    def _publish_command(self, command: ActuatorCommand) -> None:
        self.last_command = command
        self.command_pub.publish(command)

    def _answered_before(self, msg) -> bool:
        """A measurement of a period already answered (the sim re-publishes t_0 until every controller has
        answered): the same answer again, and no second step of the controller's state, so that how long the
        others took to start does not change the run."""
        if self.last_command is None or self.last_command.header.stamp != msg.header.stamp:
            return False
        self.command_pub.publish(self.last_command)
        return True

    def _count_missed(self, t, info: dict) -> None:
        """Count the periods this controller did not answer in time (see :meth:`_answer`)."""
        if self.last_stamp is not None and t - self.last_stamp > 1.5 * self.period:
            self.missed_steps += int(round((t - self.last_stamp) / self.period)) - 1  # measurements never seen
        if time.time_ns() - info["source_timestamp"] > self.watchdog_s * 1e9:
            self.missed_steps += 1  # answered after the sim's watchdog closed t_k
        self.last_stamp = t

    def _publish_estimates(self, stamp, actuator_channels, out, mode, started) -> None:
        self.fault_pub.publish(
            make_fault_estimate(stamp, actuator_channels, out.actuator_fault, self.sensor_channels, out.sensor_fault)
        )
        self._publish_status(stamp, mode, out.residual, out.saturated, started)

    def _publish_status(self, stamp, mode, residual, saturated, started) -> None:
        estimate = self.controller.pid.estimate
        tracking_error = 0.0 if estimate is None else float(np.linalg.norm(self.controller.pid.error_estimate))
        self.status_pub.publish(
            make_controller_status(
                stamp,
                mode,
                self.design.rho,
                self.design.hinf_norm,
                residual,
                tracking_error,
                saturated,
                self.missed_steps,
                (time.perf_counter() - started) * 1e3,
            )
        )


def main(args=None) -> int:
    return run_node(ControllerNode, "controller", args)


if __name__ == "__main__":
    sys.exit(main())
