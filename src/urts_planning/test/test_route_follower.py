"""The path planner's decision steps k_n without DDS: task changes, targets reached, why a map or the periodic check
replans, yielding to a peer (detour or hold) and the repeated hold request."""

import numpy as np
from planning_maps import empty_map, true_clearance

from urts_planning.core.planner import GridPlanner, PlannerConfig
from urts_planning.core.replanning import AgentPrediction, FollowConfig, ReplanReason
from urts_planning.core.route_follower import RouteFollower
from urts_planning.core.validity import GridValidity

CONFIG = PlannerConfig(robot_radius=0.25, timeout=2.0)
FOLLOW = FollowConfig(min_separation=1.0, horizon=8.0, speed=1.0, waypoint_tolerance=0.3)
ROUTE = [(5.0, 5.0, 0.0), (10.0, 5.0, 0.0), (18.0, 5.0, 0.0)]


def test_a_task_sent_again_is_no_change_and_an_empty_one_clears_the_path():
    route = RouteFollower(FOLLOW)
    assert route.finished and route.set_task("a", ROUTE) and not route.finished
    route.path = np.ones((4, 3))
    assert not route.set_task("a", np.array(ROUTE) + 0.01)  # within goal_changed's tolerance: the latched task
    assert route.set_task("a", ROUTE[:2]) and route.next_target == 0  # same id, other targets: a new route
    assert route.set_task("", ROUTE) and route.finished and len(route.path) == 0 and len(route.targets) == 0
    assert not route.set_task("", ())


def test_targets_count_as_reached_in_order_within_the_tolerance():
    route = RouteFollower(FOLLOW)
    route.set_task("a", ROUTE)
    route.advance(np.array([10.0, 5.0]))  # at the second target, but the first is not reached
    assert route.next_target == 0
    route.advance(np.array([5.2, 5.0]))
    assert route.next_target == 1
    route.advance(np.array([10.0, 5.25]))
    route.advance(np.array([18.0, 5.0]))
    assert route.next_target == 3 and route.finished


def test_a_map_replans_when_it_blocks_the_remaining_path_or_when_there_is_none():
    grid = empty_map(20.0, 10.0)
    route = RouteFollower(FOLLOW)
    validity = GridValidity(grid, CONFIG.robot_radius)
    assert route.on_map(validity, None) == ReplanReason.NONE  # no task
    route.set_task("a", ROUTE[2:])
    assert route.on_map(validity, None) == ReplanReason.NO_PLAN
    route.path = np.column_stack([np.linspace(2.0, 18.0, 161), np.full(161, 5.0), np.zeros(161)])
    assert route.on_map(validity, np.array([2.0, 5.0])) == ReplanReason.NONE
    xs, ys = grid.cell_centres()
    blocked = GridValidity(grid.with_obstacles((abs(xs - 12.0) < 1.0) & (abs(ys - 5.0) < 1.0)), 0.25)
    assert route.on_map(blocked, np.array([2.0, 5.0])) == ReplanReason.MAP_CHANGED
    assert route.on_map(blocked, np.array([15.0, 5.0])) == ReplanReason.NONE  # the box is behind
    assert route.on_map(blocked, None) == ReplanReason.NONE  # no odometry: where the path starts is unknown


def test_the_periodic_check_retries_no_plan_and_holds_and_replans_on_a_predicted_conflict():
    route = RouteFollower(FOLLOW)
    here = np.array([1.0, 5.0])
    assert route.on_check(here, []) == ReplanReason.NONE  # no task
    route.set_task("a", ROUTE[2:])
    assert route.on_check(here, []) == ReplanReason.NO_PLAN
    route.path = np.column_stack([np.linspace(1.0, 18.0, 171), np.full(171, 5.0), np.zeros(171)])
    crossing = AgentPrediction("/team_1/biped_1", (6.0, 0.0), (0.0, 1.0))  # at (6, 5) when we are, t = 5 s
    assert route.on_check(here, []) == ReplanReason.NONE
    assert route.on_check(here, [crossing]) == ReplanReason.AGENT_CONFLICT
    assert route.on_check(here, [AgentPrediction("/team_1/biped_1", (6.0, -20.0), (0.0, 1.0))]) == ReplanReason.NONE
    route.holding = True
    assert route.on_check(here, []) == ReplanReason.AGENT_CONFLICT


def test_replan_goes_round_a_peer_or_holds_short_and_a_repeated_hold_request_is_not_answered():
    grid = empty_map(20.0, 10.0)
    planner = GridPlanner(GridValidity(grid, CONFIG.robot_radius), CONFIG)
    here = np.array([1.0, 5.0])
    route = RouteFollower(FOLLOW)
    route.set_task("a", ROUTE)
    result = route.replan(planner, here, [], ReplanReason.GOAL_CHANGED)
    assert result.ok and not route.holding and np.allclose(route.path[-1, :2], ROUTE[-1][:2])

    standing = AgentPrediction("/team_1/biped_1", (8.0, 5.0))  # stands on the straight line
    result = route.replan(planner, here, [standing], ReplanReason.AGENT_CONFLICT)
    assert result.ok and not route.holding and np.allclose(route.path[-1, :2], ROUTE[-1][:2])
    gaps = np.linalg.norm(route.path[:, :2] - standing.position, axis=1)
    assert gaps.min() >= FOLLOW.min_separation - 1e-3 and true_clearance(grid, route.path).min() >= 0.25

    # a line of standing peers from wall to wall: no detour, the path ends short of them
    wall = [AgentPrediction(f"/team_1/biped_{k}", (8.0, y)) for k, y in enumerate(np.arange(0.0, 10.5, 0.5))]
    assert route.replan(planner, here, wall, ReplanReason.AGENT_CONFLICT).ok and route.holding
    held = route.path.copy()
    assert held[-1, 0] < 8.0 - FOLLOW.min_separation + CONFIG.robot_radius
    assert route.replan(planner, here, wall, ReplanReason.REQUESTED) is None
    assert np.array_equal(route.path, held) and route.holding
    assert route.replan(planner, here, wall, ReplanReason.AGENT_CONFLICT).ok  # the timer's retry is answered


def test_a_failed_replan_empties_the_path_and_keeps_the_hold():
    grid = empty_map(20.0, 10.0)
    planner = GridPlanner(GridValidity(grid, CONFIG.robot_radius), CONFIG)
    route = RouteFollower(FOLLOW)
    route.set_task("a", [(30.0, 5.0, 0.0)])  # outside the map
    route.path, route.holding = np.ones((3, 3)), True
    result = route.replan(planner, np.array([1.0, 5.0]), [], ReplanReason.GOAL_CHANGED)
    assert not result.ok and len(route.path) == 0 and route.holding
