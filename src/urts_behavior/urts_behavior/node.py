"""behavior: the behaviour layer of one agent, in /team_<j>/uav or /team_<j>/biped_<i> (paper Section II.C).

Subscribes ``task`` (urts_interfaces/Task), ``plan`` (nav_msgs/Path),
``odom`` (nav_msgs/Odometry) and ``reference`` (trajectory_msgs/
JointTrajectory for a biped, MultiDOFJointTrajectory for a UAV: only its
arrival matters, to detect lost control) and ``motion_failure``
(urts_interfaces/MotionFailure: a decision the motion planner could not
move is dropped at once and a new plan asked for). Publishes ``behavior``
(urts_interfaces/BehaviorState with the segment beta_n, latched so a late
motion planner gets the current one), ``status`` and /agent_status
(urts_interfaces/AgentStatus for the ground station) and ``replan``
(std_msgs/Empty) when the behaviour layer wants a new plan. All logic is in
``core.machine.BehaviorMachine``; this node converts messages and keeps time.
"""

from __future__ import annotations

import sys
from dataclasses import replace

from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import ParameterDescriptor
from std_msgs.msg import Empty, String
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from urts_behavior.conversions import (
    ENDED_TASK_STATES,
    agent_status_msg,
    behavior_state_msg,
    pose_from_odometry,
    task_from_msg,
)
from urts_behavior.core.fall_detection import FallThresholds, nominal_biped_base_height
from urts_behavior.core.machine import BehaviorMachine, MachineConfig, Step
from urts_behavior.core.segmentation import SegmentationConfig
from urts_common import topics
from urts_common.conversions import (
    InvalidMessage,
    check_task,
    odometry_to_arrays,
    path_to_array,
    route_to_array,
    seconds,
)
from urts_common.lean_node import LeanNode
from urts_common.msg_enums import AgentKind
from urts_common.node_main import run_node
from urts_common.parameters import declare_dataclass
from urts_common.rejections import InputRejections
from urts_common.scenario import load_scenario
from urts_interfaces.msg import AgentStatus, BehaviorState, MotionFailure, Task

NODE_PARAMETERS = {
    "scenario_file": ("", "Scenario YAML: the UAV's flight altitude and the biped's leg geometry (empty: defaults)"),
    "tick_period": (0.05, "Period of the timers and watchdogs, sim s"),
    "status_period": (0.5, "Period of the status report to the ground station, sim s"),
}


class BehaviorNode(LeanNode):
    def __init__(self, **node_options):
        super().__init__("behavior", **node_options)
        self.agent = self.get_namespace()
        _, _, kind_name = topics.parse_namespace(self.agent)
        self.kind = AgentKind.UAV if kind_name == "uav" else AgentKind.BIPED
        p = {name: self._declare(name, default, text) for name, (default, text) in NODE_PARAMETERS.items()}
        self.config = self._machine_config(self._defaults(p["scenario_file"]))
        self.machine: BehaviorMachine | None = None
        self._waiting: list[tuple[str, object]] = []  # inputs that came before the clock started

        qos = topics.qos_profiles()
        self.behavior_pub = self.create_publisher(BehaviorState, topics.BEHAVIOR, qos["latched"])
        self.status_pub = self.create_publisher(AgentStatus, topics.STATUS, qos["events"])
        self.status_all_pub = self.create_publisher(AgentStatus, topics.AGENT_STATUS_ALL, qos["events"])
        self.replan_pub = self.create_publisher(Empty, topics.REPLAN, qos["events"])
        # a task, plan or pose that cannot be used is rejected on arrival (urts_common.rejections): the machine goes
        # on with what it had
        self.rejections = InputRejections(self)
        for msg_type, topic, what, profile in (
            (Task, topics.TASK, "task", "latched"),
            (Path, topics.PLAN, "plan", "latched"),
            (Odometry, topics.ODOM_THROTTLED, "odom", "sensor"),
        ):
            self.create_subscription(
                msg_type, topic, self.rejections.guard(topic, lambda m, w=what: self._input(w, m)), qos[profile]
            )
        reference_type = MultiDOFJointTrajectory if self.kind == AgentKind.UAV else JointTrajectory
        # Best effort subscribes to reliable and best-effort publishers alike; only arrival times matter.
        self.create_subscription(reference_type, topics.REFERENCE, lambda m: self._input("reference", m), qos["sensor"])
        self.create_subscription(
            MotionFailure, topics.MOTION_FAILURE, lambda m: self._input("motion_failure", m), qos["events"]
        )
        # the launcher's notice that it starts one of this agent's nodes again (urts_bringup.monitor)
        self.create_subscription(
            String,
            topics.RESTARTING,
            lambda m: self._input("restart", m) if m.data == self.agent else None,
            qos["events"],
        )
        self.create_timer(p["tick_period"], lambda: self._input("tick", None))
        self.create_timer(p["status_period"], self._publish_status)

    # ---------------------------------------------------------- parameters
    def _declare(self, name, default, text):
        return self.declare_parameter(name, default, ParameterDescriptor(description=text)).value

    def _defaults(self, scenario_file: str) -> MachineConfig:
        """The kind's defaults, with the scenario's flight altitude and leg geometry when given."""
        config = MachineConfig.for_kind(self.kind)
        if not scenario_file:
            return config
        spec = load_scenario(scenario_file).agent(self.agent)
        if self.kind == AgentKind.UAV:
            return replace(config, takeoff_altitude=spec.flight_altitude)
        return replace(config, fall=FallThresholds.biped(nominal_biped_base_height(spec.params)))

    def _machine_config(self, base: MachineConfig) -> MachineConfig:
        """The machine's settings as parameters, declared from the core dataclasses with ``base``'s values as
        defaults; the fall thresholds under ``fall.``."""
        return replace(
            declare_dataclass(self, MachineConfig, defaults=base),
            segmentation=declare_dataclass(self, SegmentationConfig, defaults=base.segmentation),
            fall=declare_dataclass(self, FallThresholds, prefix="fall.", defaults=base.fall),
        )

    # -------------------------------------------------------------- inputs
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _input(self, what: str, msg) -> None:
        _check(what, msg)
        now = self._now()
        # The machine starts with the first odometry after sim time has started: a task turned into
        # motion before the agent's pose is known would start its segment at the origin. Until then
        # the latest task and plan wait.
        if now <= 0.0 or (self.machine is None and what != "odom"):
            if what in ("task", "plan"):
                self._waiting = [w for w in self._waiting if w[0] != what] + [(what, msg)]
            return
        if self.machine is None:
            self.machine = BehaviorMachine(self.kind, now, self.config)
            self._feed(what, msg, now)  # the odometry first: the pose every waiting input starts from
            self._publish_behavior(self.machine.snapshot(), now)
            for early, early_msg in self._waiting:
                self._feed(early, early_msg, now)
            self._waiting = []
            return
        self._feed(what, msg, now)

    def _feed(self, what: str, msg, now: float) -> None:
        m = self.machine
        if what == "task":
            step = self._on_task(msg, now)
        elif what == "plan":
            step = m.on_plan(path_to_array(msg), now)
        elif what == "odom":
            step = m.on_odom(pose_from_odometry(msg), now)
        elif what == "reference":
            step = m.on_reference(now)
        elif what == "restart":
            step = m.on_restart(now)
        elif what == "motion_failure":
            step = m.on_motion_failure(seconds(msg.decided_at), now)
        else:
            step = m.tick(now)
        self._publish_step(step, now)

    def _on_task(self, msg: Task, now: float) -> Step:
        if msg.agent and msg.agent != self.agent:
            self.get_logger().warn(f"task {msg.id} is for {msg.agent}, not {self.agent}: ignored")
            return Step()
        if msg.id and msg.state in ENDED_TASK_STATES:
            return self.machine.on_task_ended(msg.id, now)
        return self.machine.on_task(task_from_msg(msg), now)

    # ------------------------------------------------------------- outputs
    def _publish_step(self, step: Step, now: float) -> None:
        for snapshot in step.entered:
            self._publish_behavior(snapshot, now)
        if step.entered:
            self.get_logger().info(f"{' -> '.join(s.behavior.name for s in step.entered)} ({', '.join(step.rows)})")
        if step.replan_requested:
            self.replan_pub.publish(Empty())
        if step.entered or step.effects:
            self._publish_status()

    def _publish_behavior(self, snapshot, now: float) -> None:
        self.behavior_pub.publish(behavior_state_msg(snapshot, now))

    def _publish_status(self) -> None:
        if self.machine is None:
            return
        msg = agent_status_msg(self.machine.status(), self._now(), self.agent, self.kind)
        self.status_pub.publish(msg)
        self.status_all_pub.publish(msg)


def _check(what: str, msg) -> None:
    """InvalidMessage for an input the machine cannot take: a Task no agent can act on, a plan outside the map
    frame, not finite or repeating a pose (an empty plan is the path planner's "no path"), odometry not finite."""
    if what == "task":
        check_task(msg)
    elif what == "plan":
        if msg.header.frame_id not in ("", topics.MAP_FRAME):
            raise InvalidMessage(f"Path.header.frame_id is '{msg.header.frame_id}', not '{topics.MAP_FRAME}'")
        if msg.poses:
            route_to_array(msg)
    elif what == "odom":
        odometry_to_arrays(msg)


def main(args=None) -> int:
    return run_node(BehaviorNode, "behavior", args)


if __name__ == "__main__":
    sys.exit(main())
