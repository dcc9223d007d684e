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
Given ``scenario_file``, it plans with the scenario's ``seed`` (the same query
gives the same path in every run: core.planner).
"""

from __future__ import annotations

import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rclpy.action import ActionServer
from std_msgs.msg import Empty

from urts_common import topics
from urts_common.conversions import check_task, odometry_to_arrays, to_duration
from urts_common.lean_node import LeanNode
from urts_common.node_main import run_node
from urts_common.parameters import declare_dataclass
from urts_common.rejections import InputRejections
from urts_common.scenario import load_scenario
from urts_interfaces.action import ComputePathToPose
from urts_interfaces.msg import Task as TaskMsg
from urts_planning import conversions
from urts_planning.core.errors import PlanError
from urts_planning.core.peers import PeerConfig, Peers
from urts_planning.core.planner import GridPlanner, PlannerConfig, PlanResult
from urts_planning.core.replanning import FollowConfig, ReplanLog, ReplanReason
from urts_planning.core.route_follower import RouteFollower
from urts_planning.core.validity import GridValidity


class PathPlannerNode(LeanNode):
    def __init__(self, **node_kwargs):
        super().__init__("path_planner", **node_kwargs)
        peers = declare_dataclass(self, PeerConfig)
        # a mission's planners sample from its scenario's seed (the seed parameter, when given, still wins)
        defaults = PlannerConfig()
        if peers.scenario_file:
            defaults = defaults.with_scenario(load_scenario(peers.scenario_file))
        self.config = declare_dataclass(self, PlannerConfig, defaults=defaults)
        self.follow = declare_dataclass(self, FollowConfig)
        self.me = self.get_namespace()
        self.log = ReplanLog()

        self.planner: GridPlanner | None = None
        self.route = RouteFollower(self.follow)
        self.position: np.ndarray | None = None
        self.peers = Peers(self.me, self.follow.stale_after)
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
        for other in peers.names(self.me):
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
        reason = self.route.on_map(self.planner.validity, self.position)
        if reason != ReplanReason.NONE:
            self.replan(reason)

    def _on_task(self, msg: TaskMsg) -> None:
        check_task(msg)
        if not self.route.set_task(msg.id, conversions.task_targets(msg)):
            return
        if msg.id:
            self.replan(ReplanReason.GOAL_CHANGED)
        else:
            self._publish_path()

    def _on_odom(self, msg: Odometry) -> None:
        _, position, _, _, _ = odometry_to_arrays(msg)
        self.position = position[:2]
        self.route.advance(self.position)

    def _on_other_odom(self, name: str, msg: Odometry) -> None:
        _, position, _, velocity, _ = odometry_to_arrays(msg)
        self.peers.hear(name, self._now(), position, velocity)

    def _on_timer(self) -> None:
        if self.planner is None or self.position is None:
            return
        reason = self.route.on_check(self.position, self.peers.yield_to(self._now()))
        if reason != ReplanReason.NONE:
            self.replan(reason)

    # ---------------------------------------------------------- planning
    def replan(self, reason: ReplanReason) -> None:
        """A decision step k_n: a new segment of (sigma_n) from here through the remaining targets."""
        if self.route.finished:
            return
        if self.planner is None:
            self._not_ready(PlanError.NO_MAP, "no map received yet", reason)
            return
        if self.position is None:
            self._not_ready(PlanError.TF_ERROR, "no odometry yet: the start pose is unknown", reason)
            return
        result = self.route.replan(self.planner, self.position, self.peers.yield_to(self._now()), reason)
        if result is None:
            return  # the hold just published, asked for again: the timer retries every check_period
        self.log.record(self._now(), reason)
        self._publish_path()
        if not result.ok:
            self._report(result.error, f"{reason.name}: {result.message}")
            return
        note = "holding short of another agent" if self.route.holding else result.message
        poses = len(self.route.path)
        self._report(PlanError.NONE, f"{reason.name}: {note}, {poses} poses, {result.planning_time * 1e3:.1f} ms")

    def _not_ready(self, error: PlanError, message: str, reason: ReplanReason) -> None:
        """Before its first map or odometry (its start, or a respawn by the launcher mid-run) the planner reports
        and waits: an empty plan would stop an agent that still follows a good plan of the planner it replaces.
        The map's arrival or the timer plans once both are in."""
        self._report(error, f"{reason.name}: {message}; planning once it is in")

    def _publish_path(self) -> None:
        self.plan_pub.publish(conversions.poses_to_path(self._now(), self.route.path))

    def _report(self, error: PlanError, message: str) -> None:
        if error != PlanError.NONE and error != self.last_error:
            self.get_logger().warn(f"{error.name} ({int(error)}): {message}")
        self.last_error = error
        self.diag_pub.publish(conversions.plan_diagnostics(self._now(), self.me, error, message, self.route.task_id))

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
            start = conversions.pose_xy_yaw(goal.start.pose)
        elif self.position is not None:
            start = self.position
        else:
            return PlanResult(PlanError.TF_ERROR, "use_start is false and no odometry has arrived")
        return self.planner.plan(start, conversions.pose_xy_yaw(goal.goal.pose), goal.planner_id)


def main(args=None) -> int:
    return run_node(PathPlannerNode, "path_planner", args)


if __name__ == "__main__":
    sys.exit(main())
