import numpy as np
import pytest

from urts_motion.core.gait import DOUBLE, sole_centre
from urts_motion.core.kinematics import rot_z
from urts_motion.core.walking import heading_near, joined_path, plan_walk, replan_walk

L_PATH = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]


@pytest.fixture(scope="module")
def l_walk(walking_model):
    return plan_walk(walking_model, L_PATH)


def test_pattern_is_feasible_and_planned_com_is_realised(walking_model, l_walk):
    p = l_walk
    assert p.ik.ok, p.ik.problems()
    assert not p.ik.near_straight_knee.any()
    # The pelvis solve makes the full link model's CoM equal the corrected CoM;
    # the LIPM CoM differs from it only by the dynamics-filter shift.
    corrected = p.com[:, :2] - sum(c.position for c in p.corrections)
    com = walking_model.mass.com(p.pelvis, rot_z(p.pelvis_yaw), p.q)
    assert np.abs(com[:, :2] - corrected).max() < 5e-4  # 0.5 mm after the fixed-point iterations


def test_reference_derivatives_match_finite_differences(l_walk):
    p = l_walk
    dt = p.dt
    fd_v = (p.q[2:] - p.q[:-2]) / (2 * dt)
    fd_a = (p.qd[2:] - p.qd[:-2]) / (2 * dt)
    assert np.abs(fd_v - p.qd[1:-1]).max() < 1e-9
    assert np.abs(fd_a - p.qdd[1:-1]).max() < 1e-6
    # and q' stays smooth: no sample-to-sample spikes in q''
    assert np.abs(np.diff(p.qdd, axis=0)).max() * dt < 0.2 * np.abs(p.qdd).max()


def test_walk_starts_and_ends_standing_in_double_support(walking_model, l_walk):
    p = l_walk
    assert p.gait.support[0] == DOUBLE and p.gait.support[-1] == DOUBLE
    # the first rate is the one-sided difference of a start from rest: the preview accelerates the CoM at once
    # after a 0.2 s hold, so it is about qdd * dt / 2, not a velocity step
    assert np.abs(p.qd[0]).max() <= np.abs(p.qdd[:3]).max() * p.dt and np.abs(p.qd[-1]).max() < 2e-3
    left, right = p.footholds[-1], p.footholds[-2]
    mid = 0.5 * (sole_centre(left, walking_model.robot) + sole_centre(right, walking_model.robot))
    assert np.allclose(p.zmp_ref[-1], mid, atol=1e-9)
    assert np.linalg.norm(p.com[-1, :2] - mid) < 2e-3
    assert np.linalg.norm(0.5 * (left.position + right.position)[:2] - L_PATH[-1]) < 1e-6


def test_zmp_reference_has_no_steps(walking_model, l_walk):
    step = np.linalg.norm(np.diff(l_walk.zmp_ref, axis=0), axis=1)
    centres = [sole_centre(s.stance, walking_model.robot) for s in l_walk.timeline.steps]
    longest = max(np.linalg.norm(b - a) for a, b in zip(centres, centres[1:]))
    n_ds = walking_model.params.gait.double_support / l_walk.dt
    # The quintic blend peaks at 1.875 x its mean rate; a step would move a
    # whole foot-to-foot distance in one sample.
    assert step.max() <= 1.9 * longest / n_ds


def test_replan_mid_walk_is_continuous(walking_model, l_walk):
    t_replan = 3.13  # in a single-support phase
    k = l_walk.index_at(t_replan)
    assert l_walk.gait.support[k] != DOUBLE
    new = replan_walk(walking_model, l_walk, [[0.4, 0.0], [1.2, -0.6]], t_replan)
    assert new.ik.ok, new.ik.problems()
    assert np.array_equal(new.q[:k], l_walk.q[:k])
    for series in ("q", "qd", "qdd"):
        a = getattr(new, series)
        jump = np.abs(a[k] - a[k - 1]).max()
        typical = np.abs(np.diff(getattr(l_walk, series), axis=0)).max()
        assert jump <= typical + 1e-9, f"{series} jumps at the splice"
    # and it ends at the new goal
    end = 0.5 * (new.footholds[-1].position + new.footholds[-2].position)[:2]
    assert np.linalg.norm(end - [1.2, -0.6]) < 1e-6


def test_window_slices_the_rolling_reference(l_walk):
    w = l_walk.window(2.0, 0.5)
    assert l_walk.t[w][0] >= 2.0 - 1e-9 and l_walk.t[w][-1] >= 2.5 - 1e-9
    assert len(l_walk.t[w]) == int(round(0.5 / l_walk.dt)) + 1


def test_heading_near_follows_the_path_from_the_nearest_point():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    assert heading_near(path, [0.2, 0.1]) == pytest.approx(0.0)
    assert heading_near(path, [1.1, 0.5]) == pytest.approx(np.pi / 2)
    assert heading_near(path, [0.9, -0.1], ahead=0.3) == pytest.approx(np.arctan2(0.2, 0.1))


def test_feet_beside_a_path_join_it_by_a_leg_and_feet_short_of_it_walk_the_gap():
    segment = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    np.testing.assert_allclose(joined_path(segment, np.array([0.5, 0.05])), segment)  # on it: as it is
    np.testing.assert_allclose(joined_path(segment, np.array([-0.5, 0.0]))[:2], [[-0.5, 0.0], [0.0, 0.0]])  # short
    # 0.16 m beside it (a segment planned from an older pose; the integrated run's "no safe foothold at s = 0"):
    # a leg onto it 0.3 m past the nearest point, then the rest
    joined = joined_path(segment, np.array([0.0, 0.16]))
    np.testing.assert_allclose(joined, [[0.0, 0.16], [0.3, 0.0], [1.0, 0.0], [2.0, 0.0]], atol=1e-12)
