"""Footprints and once-only victim reports."""

import math

import numpy as np

from urts_common.frames import rotation_from_quaternion as quaternion_matrix
from urts_sim_bridge.core.perception import ConeFootprint, SectorFootprint, VictimDetector, cone_ranges, sector_ranges

LEVEL = np.eye(3)
CONE = ConeFootprint(half_angle=math.radians(30.0), max_range=15.0)
SECTOR = SectorFootprint(range=3.0, fov=math.radians(90.0))


def test_downward_cone_edges():
    uav = np.array([0.0, 0.0, 5.0])
    inside = np.array([5.0 * math.tan(math.radians(29.0)), 0.0, 0.0])
    outside = np.array([5.0 * math.tan(math.radians(31.0)), 0.0, 0.0])
    assert cone_ranges(uav, LEVEL, inside, CONE)[0] == np.linalg.norm(inside - uav)
    assert np.isnan(cone_ranges(uav, LEVEL, outside, CONE)[0])
    assert np.isnan(cone_ranges(np.array([0.0, 0.0, 16.0]), LEVEL, np.zeros(3), CONE)[0])  # beyond max range


def test_cone_tilts_with_the_body():
    uav = np.array([0.0, 0.0, 5.0])
    target = np.array([5.0 * math.tan(math.radians(40.0)), 0.0, 0.0])
    assert np.isnan(cone_ranges(uav, LEVEL, target, CONE)[0])
    # Pitch by -20 deg (nose up in REP 103 is negative pitch): the camera looks toward +x.
    pitched = quaternion_matrix([0.0, math.sin(math.radians(-10.0)), 0.0, math.cos(math.radians(-10.0))])
    assert pitched[0, 2] < 0  # body z leans to -x, so -z looks toward +x
    assert not np.isnan(cone_ranges(uav, pitched, target, CONE)[0])


def test_sector_range_and_field_of_view():
    robot = np.array([1.0, 1.0, 0.3])
    assert not np.isnan(sector_ranges(robot, 0.0, np.array([3.0, 2.0, 0.0]), SECTOR)[0])  # 26.6 deg off heading
    assert np.isnan(sector_ranges(robot, 0.0, np.array([2.0, 3.0, 0.0]), SECTOR)[0])  # 63 deg off heading
    assert not np.isnan(sector_ranges(robot, math.pi / 2, np.array([1.5, 3.5, 0.0]), SECTOR)[0])
    assert np.isnan(sector_ranges(robot, 0.0, np.array([4.5, 1.0, 0.0]), SECTOR)[0])  # 3.5 m away
    assert not np.isnan(sector_ranges(robot, math.pi, np.array([-0.5, 1.0, 0.0]), SECTOR)[0])  # wraps at +-pi
    # many targets at once: the same verdicts
    targets = np.array([[3.0, 2.0, 0.0], [2.0, 3.0, 0.0], [4.5, 1.0, 0.0]])
    assert np.isnan(sector_ranges(robot, 0.0, targets, SECTOR)).tolist() == [False, True, True]


def test_each_victim_reported_once_to_the_first_agent():
    detector = VictimDetector({"v1": (2.0, 0.0), "v2": (10.0, 10.0)})
    first = detector.observe(0.0, "/team_1/biped_2", np.array([0.0, 0.0, 0.3]), LEVEL, SECTOR)
    assert [(d.victim_id, d.agent) for d in first] == [("v1", "/team_1/biped_2")]
    assert first[0].range == 2.0 and first[0].position == (2.0, 0.0, 0.0)
    again = detector.observe(0.1, "/team_1/biped_2", np.array([0.0, 0.0, 0.3]), LEVEL, SECTOR)
    other = detector.observe(0.1, "/team_1/uav", np.array([2.0, 0.0, 5.0]), LEVEL, CONE)
    assert again == [] and other == []
    late = detector.observe(0.2, "/team_1/uav", np.array([10.0, 10.0, 5.0]), LEVEL, CONE)
    assert [d.victim_id for d in late] == ["v2"]
    assert set(detector.reported) == {"v1", "v2"}


def test_blocked_line_of_sight_hides_a_victim():
    detector = VictimDetector({"v1": (2.0, 0.0)}, line_of_sight=lambda a, b: False)
    assert detector.observe(0.0, "a", np.array([0.0, 0.0, 0.3]), LEVEL, SECTOR) == []
    assert detector.reported == {}
