"""path_planner: one per biped, in /team_<j>/biped_<i> (paper Section II.B).

Subscribes /map, ``task``, ``odom``, the other bipeds' odom and ``replan``
(std_msgs/Empty); publishes ``plan`` (nav_msgs/Path, map frame) and serves
the ``compute_path`` action (urts_interfaces/action/ComputePathToPose).
A replanning decision (core.replanning.ReplanReason) is taken on a new
goal, on a map change that blocks the remaining path, when a biped of
higher priority (smaller namespace) is predicted to come within
``min_separation`` within ``horizon`` seconds, or on request. Every
outcome is reported on /diagnostics with its PlanError code; a failure
publishes an empty plan (stop) and is retried every ``check_period``. Before
the first map and odometry it only reports: a planner that the launcher
respawned mid-run takes its task (latched) again and plans once it can.
"""

from __future__ import annotations

import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.action import ActionServer
from rclpy.node import Node
from std_msgs.msg import Empty

from urts_common import topics
from urts_common.conversions import check_task, make_header, odometry_to_arrays, point_to_array, to_duration
from urts_common.frames import euler_from_quaternion
from urts_common.node_main import run_node
from urts_common.parameters import declare_dataclass
from urts_common.rejections import InputRejections
from urts_common.scenario import load_scenario
from urts_interfaces.action import ComputePathToPose
from urts_interfaces.msg import Task as TaskMsg
from urts_planning import conversions
from urts_planning.core.errors import PlanError
from urts_planning.core.planner import GridPlanner, PlannerConfig, PlanResult
from urts_planning.core.replanning import (
    AgentPrediction,
    FollowConfig,
    ReplanLog,
    ReplanReason,
    conflict_discs,
    detour_around,
    first_conflict,
    goal_changed,
    path_blocked,
)
from urts_planning.core.validity import GridValidity

PARAMETERS = {
    "scenario_file": ("", "Scenario YAML; the other bipeds' namespaces come from it (empty: use 'other_agents')"),
    "other_agents": ([""], "Namespaces of the other bipeds to keep separation from, when no scenario is given"),
}


class PathPlannerNode(Node):
    def __init__(self, **node_kwargs):
        super().__init__("path_planner", **node_kwargs)
        p = {
            name: self.declare_parameter(name, default, ParameterDescriptor(description=text)).value
            for name, (default, text) in PARAMETERS.items()
        }
        self.config = declare_dataclass(self, PlannerConfig)
        self.follow = declare_dataclass(self, FollowConfig)
        self.me = self.get_namespace()
        self.log = ReplanLog()

        self.planner: GridPlanner | None = None
        self.targets = np.zeros((0, 3))
        self.next_target = 0
        self.task_id = ""
        self.position: np.ndarray | None = None
        self.others: dict[str, tuple] = {}  # name -> (sim time received, AgentPrediction)
        self.path = np.zeros((0, 3))
        self.holding = False
        self.last_error = PlanError.NONE

        qos = topics.qos_profiles()
        self.plan_pub = self.create_publisher(
            Path, topics.PLAN, qos["latched"]
        )  # late-matching subscribers get the current plan
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos["events"])
        self.create_subscription(OccupancyGrid, topics.MAP, self._on_map, qos["map"])
        # a task or pose that cannot be used is rejected (urts_common.rejections): the planner keeps its route
        self.rejections = InputRejections(self)
        self.create_subscription(
            TaskMsg, topics.TASK, self.rejections.guard(topics.TASK, self._on_task), qos["latched"]
        )
        self.create_subscription(
            Odometry, topics.ODOM_THROTTLED, self.rejections.guard(topics.ODOM_THROTTLED, self._on_odom), qos["sensor"]
        )
        self.create_subscription(Empty, topics.REPLAN, lambda _: self.replan(ReplanReason.REQUESTED), qos["events"])
        for other in self._other_bipeds(p):
            self.create_subscription(
                Odometry,
                f"{other}/{topics.ODOM_THROTTLED}",
                self.rejections.guard(
                    f"{other}/{topics.ODOM_THROTTLED}", lambda msg, name=other: self._on_other_odom(name, msg)
                ),
                qos["sensor"],
            )
        self.action = ActionServer(self, ComputePathToPose, topics.COMPUTE_PATH, self._on_compute_path)
        self.create_timer(self.follow.check_period, self._on_timer)

    def _other_bipeds(self, p) -> list[str]:
        if p["scenario_file"]:
            names = [a.namespace for a in load_scenario(p["scenario_file"]).agents() if a.kind == "biped"]
        else:
            names = [a for a in p["other_agents"] if a]
        return [n for n in names if n != self.me]

    # --------------------------------------------------------- callbacks
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_map(self, msg: OccupancyGrid) -> None:
        try:
            grid = conversions.grid_from_msg(msg, unknown_is_free=self.follow.allow_unknown)
        except ValueError as exc:
            self._report(PlanError.NO_MAP, f"/map ignored: {exc}")
            return
        self.planner = GridPlanner(GridValidity(grid, self.config.robot_radius), self.config)
        if (
            len(self.path)
            and self.position is not None
            and path_blocked(self.planner.validity, self.path, self.position)
        ):
            self.replan(ReplanReason.MAP_CHANGED)
        elif not len(self.path) and len(self.targets):
            self.replan(ReplanReason.NO_PLAN)

    def _on_task(self, msg: TaskMsg) -> None:
        check_task(msg)
        targets = conversions.task_targets(msg) if msg.id else np.zeros((0, 3))
        if msg.id == self.task_id and not goal_changed(self.targets, targets):
            return
        self.task_id, self.targets, self.next_target = msg.id, targets, 0
        if not msg.id:
            self._publish_path(np.zeros((0, 3)))
            return
        self.replan(ReplanReason.GOAL_CHANGED)

    def _on_odom(self, msg: Odometry) -> None:
        _, position, _, _, _ = odometry_to_arrays(msg)
        self.position = position[:2]
        while (
            self.next_target < len(self.targets)
            and np.linalg.norm(self.targets[self.next_target, :2] - self.position) < self.follow.waypoint_tolerance
        ):
            self.next_target += 1

    def _on_other_odom(self, name: str, msg: Odometry) -> None:
        _, position, _, velocity, _ = odometry_to_arrays(msg)
        self.others[name] = (self._now(), AgentPrediction(name, tuple(position[:2]), tuple(velocity[:2])))

    def _on_timer(self) -> None:
        if self.planner is None or self.position is None or self.next_target >= len(self.targets):
            return
        if not len(self.path) or self.holding:
            self.replan(ReplanReason.NO_PLAN if not self.holding else ReplanReason.AGENT_CONFLICT)
            return
        yield_to = self._higher_priority()
        if yield_to and first_conflict(
            self.path, self.position, self.follow.speed, yield_to, self.follow.horizon, self.follow.min_separation
        ):
            self.replan(ReplanReason.AGENT_CONFLICT)

    def _higher_priority(self) -> list[AgentPrediction]:
        """Agents we yield to: smaller namespaces (the other agent keeps its path).

        An agent not heard from for ``stale_after`` is predicted where it was
        last seen, standing still, rather than sweeping on with an old velocity.
        """
        now = self._now()
        return [
            a if now - seen <= self.follow.stale_after else AgentPrediction(a.name, a.position)
            for name, (seen, a) in self.others.items()
            if name < self.me
        ]

    # ---------------------------------------------------------- planning
    def replan(self, reason: ReplanReason) -> None:
        """A decision step k_n: a new segment of (sigma_n) from here through the remaining targets."""
        if not len(self.targets) or self.next_target >= len(self.targets):
            return
        if self.planner is None:
            self._not_ready(PlanError.NO_MAP, "no map received yet", reason)
            return
        if self.position is None:
            self._not_ready(PlanError.TF_ERROR, "no odometry yet: the start pose is unknown", reason)
            return
        result = self.planner.plan_route(self.position, self.targets[self.next_target :])
        if not result.ok:
            self._fail(result.error, result.message, reason)
            return
        was_holding = self.holding
        path, self.holding = result.poses, False
        yield_to = self._higher_priority()
        if yield_to:
            discs = conflict_discs(
                yield_to, self.position, self.config.robot_radius, self.follow.horizon, self.follow.min_separation
            )
            path, self.holding = detour_around(GridPlanner(self.planner.validity.with_discs(discs), self.config), path)
        if reason == ReplanReason.REQUESTED and was_holding and self.holding and _same_path(path, self.path):
            # the behaviour layer asks again because the hold plan ends short of its goal: the same hold again
            # would start a request-and-plan loop within one sim instant; the timer retries every check_period
            return
        self.log.record(self._now(), reason)
        self._publish_path(path)
        note = "holding short of another agent" if self.holding else result.message
        self._report(PlanError.NONE, f"{reason.name}: {note}, {len(path)} poses, {result.planning_time * 1e3:.1f} ms")

    def _not_ready(self, error: PlanError, message: str, reason: ReplanReason) -> None:
        """Before its first map or odometry (its start, or a respawn by the launcher mid-run) the planner reports
        and waits: an empty plan would stop an agent that still follows a good plan of the planner it replaces.
        The map's arrival or the timer plans once both are in."""
        self._report(error, f"{reason.name}: {message}; planning once it is in")

    def _fail(self, error: PlanError, message: str, reason: ReplanReason) -> None:
        self.log.record(self._now(), reason)
        self._publish_path(np.zeros((0, 3)))  # an empty plan: stop rather than follow a stale one
        self._report(error, f"{reason.name}: {message}")

    def _publish_path(self, poses: np.ndarray) -> None:
        self.path = np.asarray(poses, float).reshape(-1, 3)
        self.plan_pub.publish(conversions.poses_to_path(self._now(), self.path))

    def _report(self, error: PlanError, message: str) -> None:
        if error != PlanError.NONE and error != self.last_error:
            self.get_logger().warn(f"{error.name} ({int(error)}): {message}")
        self.last_error = error
        level = DiagnosticStatus.OK if error == PlanError.NONE else DiagnosticStatus.ERROR
        status = DiagnosticStatus(
            level=level,
            name=f"{self.me}/path_planner",
            message=message,
            hardware_id=self.me,
            values=[
                KeyValue(key="error_code", value=str(int(error))),
                KeyValue(key="error", value=error.name),
                KeyValue(key="task_id", value=self.task_id),
            ],
        )
        self.diag_pub.publish(DiagnosticArray(header=make_header(self._now()), status=[status]))

    # ------------------------------------------------------------ action
    def _on_compute_path(self, handle) -> ComputePathToPose.Result:
        goal = handle.request
        result = ComputePathToPose.Result()
        outcome = self._plan_request(goal)
        result.error_code, result.error_msg = int(outcome.error), outcome.message
        result.planning_time = to_duration(outcome.planning_time)
        result.path = conversions.poses_to_path(self._now(), outcome.poses)
        handle.succeed() if outcome.ok else handle.abort()
        return result

    def _plan_request(self, goal) -> PlanResult:
        frames = {"", topics.MAP_FRAME}
        if goal.goal.header.frame_id not in frames or (goal.use_start and goal.start.header.frame_id not in frames):
            return PlanResult(PlanError.TF_ERROR, f"poses must be in the '{topics.MAP_FRAME}' frame (no tf here)")
        if self.planner is None:
            return PlanResult(PlanError.NO_MAP, "no map received yet")
        if goal.use_start:
            start = _pose_xy_yaw(goal.start.pose)
        elif self.position is not None:
            start = self.position
        else:
            return PlanResult(PlanError.TF_ERROR, "use_start is false and no odometry has arrived")
        return self.planner.plan(start, _pose_xy_yaw(goal.goal.pose), goal.planner_id)


def _pose_xy_yaw(pose) -> np.ndarray:
    q = pose.orientation
    yaw = euler_from_quaternion(np.array([q.x, q.y, q.z, q.w]))[2]
    return np.append(point_to_array(pose.position)[:2], yaw)


def _same_path(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.allclose(a, b, atol=1e-6))


def main(args=None) -> int:
    return run_node(PathPlannerNode, "path_planner", args)


if __name__ == "__main__":
    sys.exit(main())
