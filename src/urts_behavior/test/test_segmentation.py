"""Segmentation of sigma_n into beta_n (eqs. (1)-(2))."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from urts_behavior.core.behaviors import Behavior, Category, category_of
from urts_behavior.core.segmentation import SegmentationConfig, douglas_peucker, length_ahead, segment_plan

W, T, L = Behavior.WALKING, Behavior.TURNING, Behavior.LOOK_AROUND


def kinds(segments):
    return [s.behavior for s in segments]


def dense(*corners, step=0.05):
    """A polyline through ``corners`` sampled every ``step`` m (like the planner's output)."""
    pts = [np.asarray(corners[0], dtype=float)]
    for a, b in zip(corners[:-1], corners[1:]):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        n = max(int(np.ceil(np.linalg.norm(b - a) / step)), 1)
        pts += [a + (b - a) * k / n for k in range(1, n + 1)]
    return np.array(pts)


def test_straight_path_is_one_walking_segment_covering_all_of_it():
    path = dense((0, 0, 0), (3, 0, 0))
    segs = segment_plan(path, moving=W, start_yaw=0.0)
    assert kinds(segs) == [W]
    assert (segs[0].start_index, segs[0].end_index) == (0, len(path) - 1)
    np.testing.assert_allclose(segs[0].points, path)


def test_sharp_corner_gets_a_turn_in_place_with_the_new_heading():
    path = dense((0, 0, 0), (2, 0, 0), (2 - np.sqrt(2), np.sqrt(2), 0))  # 135 deg
    segs = segment_plan(path, moving=W, start_yaw=0.0)
    assert kinds(segs) == [W, T, W]
    corner = int(np.argmin(np.linalg.norm(path - [2, 0, 0], axis=1)))
    assert segs[0].end_index == segs[1].start_index == segs[2].start_index == corner
    assert segs[1].target_yaw == pytest.approx(3 * np.pi / 4)
    assert len(segs[1].points) == 0  # an action carries no path


def test_corners_up_to_120_deg_are_walked_through():
    """The footstep planner turns while it walks (shorter steps through the corner): no stop, no turn in place."""
    for degrees in (30, 90, 119):
        heading = np.radians(degrees)
        path = dense((0, 0, 0), (2, 0, 0), (2 + 2 * np.cos(heading), 2 * np.sin(heading), 0))
        assert kinds(segment_plan(path, moving=W, start_yaw=0.0)) == [W], degrees


def test_gentle_bend_is_walked_and_a_rounded_sharp_corner_is_still_one_turn():
    gentle = dense((0, 0, 0), (2, 0, 0), (4, 2 * np.tan(np.radians(30)), 0))
    assert kinds(segment_plan(gentle, moving=W, start_yaw=0.0)) == [W]
    # A 90-degree corner cut into three 30-degree kinks, each under a 60 deg threshold on its own.
    rounded = dense((0, 0, 0), (2, 0, 0), (2.1, 0.0268, 0), (2.1732, 0.1, 0), (2.2, 0.2, 0), (2.2, 2, 0))
    config = SegmentationConfig(turn_threshold=np.pi / 3, simplify_tolerance=0.1)
    assert kinds(segment_plan(rounded, moving=W, start_yaw=0.0, config=config)) == [W, T, W]


def test_leaving_against_the_current_heading_starts_with_a_turn():
    segs = segment_plan(dense((0, 0, 0), (0, -2, 0)), moving=W, start_yaw=np.pi / 2)
    assert kinds(segs) == [T, W]
    assert segs[0].target_yaw == pytest.approx(-np.pi / 2)
    assert kinds(segment_plan(dense((0, 0, 0), (0, -2, 0)), moving=W, start_yaw=-np.pi / 2)) == [W]
    # up to 120 deg off, the walk itself turns on the spot first
    assert kinds(segment_plan(dense((0, 0, 0), (0, -2, 0)), moving=W, start_yaw=np.radians(20))) == [W]


def test_search_waypoints_on_the_path_become_look_arounds_there():
    path = dense((0, 0, 0), (2, 0, 0), (4, 0, 0))
    stops = np.array([[2.01, 0.1, 0.0], [4, 0, 0], [9, 9, 0]])  # the last is nowhere near the path
    segs = segment_plan(path, moving=W, start_yaw=0.0, stops=stops)
    assert kinds(segs) == [W, L, W, L]
    assert [s.stop_index for s in segs if s.behavior == L] == [0, 1]
    np.testing.assert_allclose(segs[0].points[-1], [2, 0, 0], atol=1e-9)


def test_steep_stretch_is_climbing_between_walks():
    path = np.array([[0, 0, 0], [1, 0, 0], [1.5, 0, 0.3], [2.5, 0, 0.3]], dtype=float)
    segs = segment_plan(path, moving=W, start_yaw=0.0)
    assert kinds(segs) == [W, Behavior.CLIMBING, W]
    assert [(s.start_index, s.end_index) for s in segs] == [(0, 1), (1, 2), (2, 3)]


def test_uav_flies_the_whole_path_as_one_segment_however_sharp():
    path = np.array([[0, 0, 3], [4, 0, 3], [4, 1, 3], [0, 1, 3]], dtype=float)
    config = SegmentationConfig(turn_threshold=None, max_walk_slope=None)
    segs = segment_plan(path, moving=Behavior.FLYING, start_yaw=np.pi, config=config)
    assert kinds(segs) == [Behavior.FLYING]
    np.testing.assert_allclose(segs[0].points, path)


def test_degenerate_paths_and_bad_behaviour():
    assert segment_plan(np.zeros((3, 3)), moving=W) == []  # one repeated point: nowhere to go
    assert kinds(segment_plan(np.zeros((1, 3)), moving=W, stops=[[0, 0, 0]])) == [L]
    with pytest.raises(ValueError, match="not a moving"):
        segment_plan(dense((0, 0, 0), (1, 0, 0)), moving=Behavior.STANDING)


def test_douglas_peucker_keeps_ends_and_the_corner_only():
    path = dense((0, 0), (1, 0), (1, 1), step=0.1)[:, :2]
    kept = douglas_peucker(path, 0.01)
    assert [tuple(np.round(path[k], 6)) for k in kept] == [(0, 0), (1, 0), (1, 1)]


polylines = st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0, 0.5)), min_size=2, max_size=12)


@settings(max_examples=150, deadline=None)
@given(polylines, st.floats(-np.pi, np.pi))
def test_moving_segments_tile_the_path_in_order(points, yaw):
    path = np.array(points)
    segs = segment_plan(path, moving=W, start_yaw=yaw)
    moving = [s for s in segs if category_of(s.behavior) == Category.MOVING]
    distinct = [i for i in range(len(path)) if i == 0 or np.linalg.norm(path[i] - path[i - 1]) > 1e-6]
    if len(distinct) < 2:
        assert moving == []
        return
    assert moving[0].start_index == distinct[0] and moving[-1].end_index == distinct[-1]
    for a, b in zip(moving[:-1], moving[1:]):
        assert a.end_index == b.start_index  # contiguous: beta_n stays aligned with sigma_n
    for s in moving:
        np.testing.assert_allclose(s.points[0], path[s.start_index])
        np.testing.assert_allclose(s.points[-1], path[s.end_index])
    for a, b in zip(segs[:-1], segs[1:]):
        assert not (a.behavior == T and b.behavior == T)
    assert all(len(s.points) == 0 for s in segs if category_of(s.behavior) != Category.MOVING)


def test_length_ahead_projects_onto_the_edges():
    route = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 5.0, 0.0]])
    assert length_ahead(route, np.array([0.0, 0.0, 0.0])) == pytest.approx(15.0)
    assert length_ahead(route, np.array([4.0, 0.3, 0.0])) == pytest.approx(11.0)  # beside the first edge
    assert length_ahead(route, np.array([10.2, 2.0, 0.0])) == pytest.approx(3.0)
    assert length_ahead(route, np.array([12.0, 9.0, 0.0])) == pytest.approx(0.0)  # past the end
    assert length_ahead(route[:1], np.zeros(3)) == 0.0


def test_a_short_plan_that_leaves_facing_away_is_walked_backward_and_a_long_one_turned_for():
    """back_walk_max: one stretch of 0.8 m behind the robot is a back walk (target yaw = its end heading + pi, the
    motion planner's walk_facing), 1.5 m gets a turn in place first, and 0.8 m with a corner too."""
    behind = dense((0, 0, 0), (-0.8, 0, 0))
    segs = segment_plan(behind, moving=W, start_yaw=0.0)
    assert kinds(segs) == [W] and segs[0].target_yaw == pytest.approx(0.0, abs=1e-9)
    assert kinds(segment_plan(dense((0, 0, 0), (-1.5, 0, 0)), moving=W, start_yaw=0.0)) == [T, W]
    cornered = np.vstack([dense((0, 0, 0), (-0.4, 0, 0)), dense((-0.4, 0, 0), (-0.4, -0.4, 0))[1:]])
    assert kinds(segment_plan(cornered, moving=W, start_yaw=0.0, config=SegmentationConfig(turn_threshold=1.0))) == [
        T,
        W,
        T,
        W,
    ]
    assert kinds(segment_plan(behind, moving=W, start_yaw=0.0, config=SegmentationConfig(back_walk_max=0.0))) == [T, W]
