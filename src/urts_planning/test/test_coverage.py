"""Search routes cover >= 98 % of each team area's free space, measured on the grid."""

import numpy as np
import pytest
from planning_maps import true_clearance

from urts_planning.core.coverage import (
    biped_route,
    camera_half_width,
    disc_footprint,
    footprint_coverage,
    lawnmower,
    square_footprint,
)
from urts_planning.core.occupancy import random_box_map
from urts_planning.core.partition import Region, partition_teams, split_equal_free
from urts_planning.core.search_tasks import SearchConfig, make_search_tasks, plan_teams
from urts_planning.core.tasks import AgentType
from urts_planning.core.validity import GridValidity

TEAMS = {
    1: ["/team_1/uav", "/team_1/biped_2", "/team_1/biped_3"],
    2: ["/team_2/uav", "/team_2/biped_2", "/team_2/biped_3"],
    3: ["/team_3/uav", "/team_3/biped_2"],
}


@pytest.fixture(scope="module")
def world():
    grid = random_box_map(60.0, 0.1, 0.10, np.random.default_rng(7))
    config = SearchConfig()
    validity = GridValidity(grid, config.robot_radius)
    return grid, config, validity, make_search_tasks(grid, TEAMS, config, validity)


def test_partition_gives_equal_free_area_and_tiles_the_map(world):
    grid = world[0]
    areas = partition_teams(grid, 4)
    masks = [a.mask(grid) for a in areas]
    assert np.array_equal(np.sum(masks, axis=0), np.ones(grid.shape))  # disjoint and complete
    free = np.array([(m & grid.free_mask).sum() for m in masks])
    assert free.max() - free.min() <= 0.01 * free.mean() + 2 * grid.shape[0]  # equal up to a column of cells
    strips = split_equal_free(grid, areas[0], 3, axis=1)
    assert strips[0].y_min == areas[0].y_min and strips[-1].y_max == areas[0].y_max


def test_every_team_area_is_covered_by_the_uav_and_by_the_bipeds(world):
    grid, config, validity, tasks = world
    half = camera_half_width(config.uav_altitude, config.uav_fov)
    for plan in plan_teams(grid, {t: len(a) - 1 for t, a in TEAMS.items()}):
        mine = [t for t in tasks if t.team == plan.team]
        uav = [t for t in mine if t.required_type == AgentType.UAV]
        bipeds = [t for t in mine if t.required_type == AgentType.BIPED]
        assert len(uav) == 1 and len(bipeds) == len(TEAMS[plan.team]) - 1
        assert np.allclose(uav[0].waypoints[:, 2], config.uav_altitude)
        seen_from_air = square_footprint(grid, uav[0].waypoints, half)
        assert footprint_coverage(grid, plan.area, seen_from_air) >= 0.98
        seen_on_ground = np.zeros(grid.shape, bool)
        for task in bipeds:
            seen_on_ground |= disc_footprint(grid, task.waypoints, config.biped_sensor_range, validity)
        assert footprint_coverage(grid, plan.area, seen_on_ground) >= 0.98


def test_biped_waypoints_are_valid_reachable_and_in_one_component(world):
    grid, config, validity, tasks = world
    for task in (t for t in tasks if t.required_type == AgentType.BIPED):
        assert true_clearance(grid, task.waypoints).min() >= config.robot_radius
        labels = {validity.component_of(p) for p in task.waypoints}
        assert len(labels) == 1 and 0 not in labels


def test_lawnmower_lane_spacing_follows_the_footprint():
    region = Region(0.0, 100.0, 0.0, 40.0)
    waypoints = lawnmower(region, altitude=10.0, fov=np.radians(60.0), overlap=0.2)
    lanes = np.unique(waypoints[:, 1])
    spacing = 2 * camera_half_width(10.0, np.radians(60.0)) * 0.8
    assert np.diff(lanes).max() <= spacing + 1e-9
    assert lanes.min() <= spacing / 2 + 1e-9 and 40.0 - lanes.max() <= spacing / 2 + 1e-9
    assert set(waypoints[:, 0]) == {0.0, 100.0}  # lanes along the long side, edge to edge


def test_obstacles_in_the_way_bend_the_lanes_not_the_coverage():
    grid = random_box_map(20.0, 0.1, 0.0, np.random.default_rng(0))
    xs, ys = grid.cell_centres()
    grid = grid.with_obstacles((abs(xs - 10.0) < 3.0) & (abs(ys - 10.0) < 3.0))  # a 6 m block in the middle
    validity = GridValidity(grid, 0.25)
    region = Region(0.0, 20.0, 0.0, 20.0)
    route = biped_route(validity, region, sensor_range=2.0)
    assert validity.points_valid(route).all()
    assert footprint_coverage(grid, region, disc_footprint(grid, route, 2.0, validity)) >= 0.98
