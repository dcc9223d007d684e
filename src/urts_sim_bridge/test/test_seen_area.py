"""Coverage as area seen (issue 11, item 2): footprints rasterised on the map grid, occlusion, the published grid."""

import copy
import math

import numpy as np
import pytest
import yaml

from urts_common.coverage_grid import NOT_FREE, SEEN, UNSEEN, seen_fraction
from urts_common.scenario import default_scenario_path, parse_scenario
from urts_sim_bridge.core.occupancy import OCCUPIED, rasterize
from urts_sim_bridge.core.perception import ConeFootprint, SectorFootprint
from urts_sim_bridge.core.seen_area import SeenArea
from urts_sim_bridge.core.world import SarWorld

LEVEL = np.eye(3)
CONE = ConeFootprint(half_angle=math.radians(30.0), max_range=15.0)
SECTOR = SectorFootprint(range=3.0, fov=math.radians(90.0))
BIPED = "/team_1/biped_2"  # default scenario: spawned at (3.0, 1.5) facing +x


def test_a_level_uav_sees_the_disc_under_it():
    seen = SeenArea(rasterize(20.0, 20.0, 0.1, []))
    altitude = 5.0
    new = seen.observe(np.array([10.0, 10.0, altitude]), LEVEL, CONE)
    radius = altitude * math.tan(CONE.half_angle)  # 2.89 m
    assert new == pytest.approx(math.pi * radius**2 / 0.01, rel=0.01)
    assert seen.fraction == pytest.approx(new / 40000)
    rows, cols = np.nonzero(seen.seen)
    distance = np.hypot((cols + 0.5) * 0.1 - 10.0, (rows + 0.5) * 0.1 - 10.0)
    assert distance.max() <= radius
    assert seen.observe(np.array([10.0, 10.0, altitude]), LEVEL, CONE) == 0  # seen stays seen, counted once


def test_a_uav_above_its_slant_range_sees_nothing():
    seen = SeenArea(rasterize(20.0, 20.0, 0.1, []))
    assert seen.observe(np.array([10.0, 10.0, 16.0]), LEVEL, CONE) == 0 and seen.fraction == 0.0


def test_a_sweep_covers_the_free_area_and_obstacles_do_not_count():
    box = [(4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0)]
    grid = rasterize(10.0, 10.0, 0.1, [box])
    seen = SeenArea(grid)
    for x in np.arange(1.0, 10.0, 2.0):  # lanes 2 m apart, footprint 2.3 m wide at 2 m
        for y in np.arange(0.0, 10.1, 0.5):
            seen.observe(np.array([x, y, 2.0]), LEVEL, CONE)
    assert seen.fraction == 1.0
    values = seen.grid_values()
    assert set(np.unique(values)) == {SEEN, NOT_FREE}
    assert np.all((values == NOT_FREE) == (grid.data == OCCUPIED))
    assert seen_fraction(values) == 1.0 and seen_fraction(np.where(values == SEEN, UNSEEN, values)) == 0.0


def test_the_biped_sector_sees_ahead_only_and_the_grid_says_so():
    seen = SeenArea(rasterize(10.0, 10.0, 0.1, []))
    seen.observe(np.array([5.0, 5.0, 0.3]), LEVEL, SECTOR)  # facing +x
    assert seen.fraction == pytest.approx(math.pi * 9.0 / 4.0 / 100.0, rel=0.05)  # cells on the 45 deg edges count
    values = seen.grid_values()
    assert values[50, 70] == SEEN and values[50, 30] == UNSEEN and values[70, 50] == UNSEEN


def test_the_line_of_sight_decides_which_cells_count():
    seen = SeenArea(rasterize(10.0, 10.0, 0.1, []), lambda sensor, targets: targets[:, 1] < 5.0)
    seen.observe(np.array([5.0, 5.0, 5.0]), LEVEL, CONE)
    rows, _ = np.nonzero(seen.seen)
    assert len(rows) > 0 and (rows + 0.5).max() * 0.1 < 5.0


def test_in_pybullet_a_wall_hides_what_lies_behind_it():
    with open(default_scenario_path()) as handle:
        data = yaml.safe_load(handle)
    walled = copy.deepcopy(data)
    walled["obstacles"] = data["obstacles"] + [{"type": "box", "center": [4.2, 1.5], "size": [0.2, 1.0, 1.0]}]
    fractions, behind = [], []
    for scenario in (data, walled):
        with SarWorld(parse_scenario(scenario)) as world:
            area = world.observe_area()
            fractions.append(area.fraction)
            behind.append(bool(area.seen[world.occupancy_grid().cell(5.0, 1.5)]))
    assert behind == [True, False]  # the biped at (3.0, 1.5) facing +x; the wall at x = 4.2
    assert 0.0 < fractions[1] < fractions[0]
