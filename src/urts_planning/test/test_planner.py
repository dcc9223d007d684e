"""Planner on maps with known answers, and every failure with its error code."""

import time

import numpy as np
import pytest
from planning_maps import assert_valid_path, densify, empty_map, true_clearance, wall_map

from urts_planning.core.errors import PlanError
from urts_planning.core.planner import PLANNER_IDS, GridPlanner, PlannerConfig, plan_path

CONFIG = PlannerConfig(robot_radius=0.25, timeout=2.0, path_resolution=0.1)


def test_open_map_gives_the_straight_line(open_map):
    result = plan_path(open_map, (1.0, 1.0), (19.0, 9.0, 0.5), CONFIG)
    assert_valid_path(open_map, result, (1.0, 1.0), (19.0, 9.0))
    assert result.length == pytest.approx(np.hypot(18.0, 8.0), rel=1e-9)
    assert result.poses[-1, 2] == 0.5  # final pose takes the goal's yaw
    assert np.allclose(result.poses[:-1, 2], np.arctan2(8.0, 18.0))


@pytest.mark.parametrize("planner_id", PLANNER_IDS)
@pytest.mark.parametrize("space", ["R2", "SE2"])
def test_every_planner_goes_through_the_door(door_map, planner_id, space):
    config = PlannerConfig(robot_radius=0.25, timeout=0.3 if planner_id == "RRTstar" else 2.0, space=space)
    start, goal = np.array([2.0, 2.0]), np.array([18.0, 2.0])
    result = plan_path(door_map, start, goal, config, planner_id=planner_id)
    assert_valid_path(door_map, result, start, goal)
    # the only way is through the doorway y in [7, 9] (shrunk by the radius) at x in [9.5, 10.5]
    at_wall = result.poses[(result.poses[:, 0] > 9.5) & (result.poses[:, 0] < 10.5)]
    assert len(at_wall) and (at_wall[:, 1] > 7.0 + 0.25).all() and (at_wall[:, 1] < 9.0 - 0.25).all()
    # shortest path: start -> door corner -> goal; a sampled path is never shorter
    shortest = 2 * np.hypot(9.5 - 2.0, (7.0 + 0.25) - 2.0) + 1.0
    assert shortest - 0.1 <= result.length <= 1.6 * shortest


def test_a_door_wider_than_the_robot_is_found_and_a_narrower_one_is_not():
    # doorway 1.0 m: passable for radius 0.25 (the grid's safety margin is sqrt(2) res + res / 4 a side),
    # physically closed for radius 0.55
    grid = wall_map(gap_y=(4.5, 5.5))
    assert plan_path(grid, (2.0, 5.0), (18.0, 5.0), CONFIG).ok
    wide = PlannerConfig(robot_radius=0.55, timeout=2.0)
    assert plan_path(grid, (2.0, 5.0), (18.0, 5.0), wide).error == PlanError.NO_VALID_PATH


@pytest.mark.parametrize(
    "start, goal, code",
    [
        ((-1.0, 5.0), (18.0, 5.0), PlanError.START_OUTSIDE_MAP),
        ((2.0, 5.0), (25.0, 5.0), PlanError.GOAL_OUTSIDE_MAP),
        ((10.0, 5.0), (18.0, 5.0), PlanError.START_OCCUPIED),  # inside the wall
        ((2.0, 5.0), (10.3, 2.0), PlanError.GOAL_OCCUPIED),
        ((2.0, 5.0), (9.3, 2.0), PlanError.GOAL_OCCUPIED),  # free cell but within the footprint radius
        ((2.0, 5.0), (18.0, 5.0), PlanError.NO_VALID_PATH),  # the wall closes the map
    ],
)
def test_failures_have_their_error_code_and_answer_at_once(closed_map, start, goal, code):
    t0 = time.perf_counter()
    result = plan_path(closed_map, start, goal, CONFIG)
    assert result.error == code, result.message
    assert len(result.poses) == 0 and result.message
    assert time.perf_counter() - t0 < 1.0  # never waits for the 2 s timeout


@pytest.mark.parametrize(
    "start, goal, code",
    [
        ((float("nan"), 5.0), (18.0, 5.0), PlanError.START_OUTSIDE_MAP),
        ((2.0, 5.0), (18.0, float("inf")), PlanError.GOAL_OUTSIDE_MAP),
    ],
)
def test_a_point_that_is_not_a_number_is_named_so(closed_map, start, goal, code):
    result = plan_path(closed_map, start, goal, CONFIG)
    assert result.error == code and "is not finite" in result.message, result.message


def test_no_map_and_invalid_planner(door_map):
    assert plan_path(None, (1, 1), (2, 2)).error == PlanError.NO_MAP
    result = plan_path(door_map, (2.0, 2.0), (18.0, 2.0), CONFIG, planner_id="AStar")
    assert result.error == PlanError.INVALID_PLANNER and "RRTConnect" in result.message


def test_timeout_is_reported_and_bounded():
    # a long zig-zag maze: connected, but not solvable in 2 ms
    grid = empty_map(24.0, 10.0)
    xs, ys = grid.cell_centres()
    walls = np.zeros(grid.shape, bool)
    for k, x in enumerate(np.arange(3.0, 22.0, 3.0)):
        gap = (ys > 8.0) if k % 2 == 0 else (ys < 2.0)
        walls |= (xs >= x) & (xs < x + 0.3) & ~gap
    grid = grid.with_obstacles(walls)
    planner = GridPlanner.for_map(grid, PlannerConfig(timeout=0.002))
    t0 = time.perf_counter()
    result = planner.plan((1.0, 5.0), (23.0, 5.0))
    assert result.error == PlanError.TIMEOUT
    assert time.perf_counter() - t0 < 0.5
    assert planner.plan((1.0, 5.0), (23.0, 5.0), timeout=5.0).ok  # same query, enough time


def test_a_broken_validity_check_is_an_unknown_error_not_a_crash(door_map):
    planner = GridPlanner.for_map(door_map, CONFIG)
    planner.validity.segment_valid = None  # not callable: the planner must catch what follows
    result = planner.plan((2.0, 2.0), (18.0, 2.0))
    assert result.error == PlanError.UNKNOWN and "TypeError" in result.message


def test_route_skips_unreachable_waypoints(closed_map):
    planner = GridPlanner.for_map(closed_map, CONFIG)
    waypoints = np.array([[2.0, 2.0, 0.0], [15.0, 5.0, 0.0], [8.0, 8.0, 0.0], [10.0, 5.0, 0.0]])
    result = planner.plan_route((1.0, 1.0), waypoints)
    assert result.ok and result.skipped == (1, 3)  # across the wall, inside the wall
    assert np.allclose(result.poses[-1, :2], (8.0, 8.0))
    assert true_clearance(closed_map, densify(result.poses)).min() >= CONFIG.robot_radius
