"""Replanning decisions k_n (Section II.B): goal change, map change on the path, predicted conflicts."""

import numpy as np
from planning_maps import densify, empty_map, true_clearance

from urts_planning.core.planner import GridPlanner, PlannerConfig
from urts_planning.core.replanning import (
    AgentPrediction,
    ReplanLog,
    ReplanReason,
    conflict_discs,
    detour_around,
    first_conflict,
    goal_changed,
    hold_short,
    path_blocked,
    predict_along_path,
)
from urts_planning.core.validity import GridValidity

CONFIG = PlannerConfig(robot_radius=0.25, timeout=2.0)


def test_goal_change_is_a_decision_only_beyond_tolerance():
    assert goal_changed(None, (1.0, 2.0))
    assert not goal_changed((1.0, 2.0), (1.02, 2.0), tolerance=0.05)
    assert goal_changed((1.0, 2.0), (1.2, 2.0), tolerance=0.05)
    route = np.array([[0.0, 0.0, 0.0], [5.0, 0.0, 0.0]])
    assert goal_changed(route, route[:1]) and not goal_changed(route, route.copy())
    empty = np.zeros((0, 3))  # a task with no waypoints, sent twice (crashed the node once)
    assert not goal_changed(empty, empty.copy()) and goal_changed(empty, route)


def test_obstacle_appearing_mid_path_triggers_a_replan_around_it():
    grid = empty_map(20.0, 10.0)
    planner = GridPlanner.for_map(grid, CONFIG)
    first = planner.plan((1.0, 5.0), (19.0, 5.0))
    assert first.ok
    position = first.poses[60, :2]  # the robot has walked 6 m
    # a box appears ahead on the path, another one behind the robot
    xs, ys = grid.cell_centres()
    ahead = (abs(xs - 12.0) < 1.0) & (abs(ys - 5.0) < 2.0)
    behind = (abs(xs - 3.0) < 0.5) & (abs(ys - 5.0) < 0.5)
    updated = grid.with_obstacles(ahead)
    validity = GridValidity(updated, CONFIG.robot_radius)
    assert path_blocked(validity, first.poses, position)
    assert not path_blocked(GridValidity(grid.with_obstacles(behind), CONFIG.robot_radius), first.poses, position)
    second = GridPlanner(validity, CONFIG).plan(position, (19.0, 5.0))
    assert second.ok and not path_blocked(validity, second.poses, position)
    assert true_clearance(updated, densify(second.poses)).min() >= CONFIG.robot_radius
    assert second.poses[:, 1].max() > 7.0 or second.poses[:, 1].min() < 3.0  # it went round the box


def test_crossing_agents_conflict_is_predicted_only_when_they_meet_in_time():
    path = np.column_stack([np.linspace(0.0, 10.0, 101), np.full(101, 5.0)])  # east along y = 5
    # another agent crosses x = 5 going north, arriving when we do (t = 5 s at 1 m/s)
    meets = AgentPrediction("b", (5.0, 0.0), (0.0, 1.0))
    late = AgentPrediction("c", (5.0, -20.0), (0.0, 1.0))  # crosses 20 s later
    hit = first_conflict(path, (0.0, 5.0), 1.0, [meets, late], horizon=8.0, min_separation=1.0)
    assert hit is not None and hit[0] == "b" and 4.0 <= hit[1] <= 5.0
    assert first_conflict(path, (0.0, 5.0), 1.0, [late], horizon=8.0, min_separation=1.0) is None
    assert first_conflict(path, (0.0, 5.0), 1.0, [meets], horizon=3.0, min_separation=1.0) is None  # beyond horizon


def test_replanning_around_predicted_positions_keeps_the_separation():
    grid = empty_map(20.0, 10.0)
    other = AgentPrediction("b", (10.0, 1.0), (0.0, 0.5))  # walks north through the middle
    discs = conflict_discs([other], (1.0, 5.0), CONFIG.robot_radius, horizon=12.0, min_separation=1.0)
    planner = GridPlanner.for_map(grid, CONFIG, discs)
    result = planner.plan((1.0, 5.0), (19.0, 5.0))
    assert result.ok
    swept = other.at(np.arange(0.0, 12.0, 0.05))
    gaps = np.linalg.norm(densify(result.poses)[:, None, :] - swept[None, :, :], axis=-1)
    assert gaps.min() >= 1.0 - 0.05  # swept discs sampled every 0.25 s at 0.5 m/s


def test_a_too_close_agent_shrinks_its_disc_and_hold_short_stops_before_it():
    discs = conflict_discs([AgentPrediction("b", (2.0, 5.0))], (1.5, 5.0), 0.25, horizon=1.0, min_separation=1.0)
    assert all(np.hypot(1.5 - x, 5.0 - y) > r + 0.25 for x, y, r in discs)  # our start stays valid
    grid = empty_map(20.0, 10.0)
    path = np.column_stack([np.linspace(1.0, 19.0, 181), np.full(181, 5.0)])
    blocked = GridValidity(grid, 0.25, [(10.0, 5.0, 0.75)])
    prefix = hold_short(path, blocked)
    assert 0 < len(prefix) < len(path) and prefix[-1, 0] < 10.0 - 1.0 + 1e-9


def test_own_prediction_and_segments_log():
    path = np.column_stack([np.linspace(0.0, 10.0, 11), np.zeros(11)])
    own = predict_along_path(path, (2.0, 0.1), 0.5, [0.0, 2.0, 100.0])
    assert np.allclose(own, [[2.0, 0.0], [3.0, 0.0], [10.0, 0.0]])
    log = ReplanLog()
    for stamp, reason in [(0.0, ReplanReason.NO_PLAN), (1.0, ReplanReason.NONE), (4.0, ReplanReason.MAP_CHANGED)]:
        log.record(stamp, reason)
    assert log.segments(9.0) == [(0.0, 4.0, ReplanReason.NO_PLAN), (4.0, 9.0, ReplanReason.MAP_CHANGED)]


def test_detour_around_replaces_only_the_blocked_stretch_or_holds():
    grid = empty_map(20.0, 10.0)
    route = np.column_stack([np.linspace(1.0, 19.0, 181), np.full(181, 5.0), np.zeros(181)])
    planner = GridPlanner(GridValidity(grid, 0.25, [(10.0, 5.0, 0.75)]), CONFIG)
    path, holding = detour_around(planner, route)
    assert not holding and np.allclose(path[0, :2], route[0, :2]) and np.allclose(path[-1, :2], route[-1, :2])
    dense = densify(path)
    # Clear of the disc; OMPL checks motions at a finite resolution, so a chord
    # between two checked states may graze it by a fraction of a millimetre.
    assert np.hypot(dense[:, 0] - 10.0, dense[:, 1] - 5.0).min() > 0.75 + 0.25 - 1e-3
    assert true_clearance(grid, dense).min() >= 0.25
    assert np.allclose(path[:50, :2], route[:50, :2])  # untouched before the disc
    assert np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1).min() > 1e-6  # no repeated vertex at the joins
    walled = GridPlanner(GridValidity(grid, 0.25, [(10.0, y, 0.75) for y in np.arange(0.0, 10.5, 0.5)]), CONFIG)
    held, holding = detour_around(walled, route)
    assert holding and held[-1, 0] < 10.0 - 1.0 + 1e-9 and walled.validity.points_valid(held).all()


def test_a_path_just_planned_is_never_reported_blocked():
    from urts_planning.core.occupancy import random_box_map

    grid = random_box_map(20.0, 0.1, 0.12, np.random.default_rng(5), box_range_m=(0.5, 2.0))
    planner = GridPlanner.for_map(grid, CONFIG)
    rng = np.random.default_rng(6)
    valid = np.argwhere(planner.validity.valid_mask)
    planned = 0
    for _ in range(20):
        a, b = (valid[rng.integers(len(valid))][::-1] + 0.5) * 0.1, (valid[rng.integers(len(valid))][::-1] + 0.5) * 0.1
        result = planner.plan(a, b)
        if result.ok:
            planned += 1
            assert not path_blocked(planner.validity, result.poses, a)
    assert planned >= 10
