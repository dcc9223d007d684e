import numpy as np
import pytest

from urts_common.robots import BipedParams
from urts_motion.core.footsteps import (
    FootstepParams,
    plan_footholds,
    polygon_gap,
    relative_pose,
    sole_corners,
    wrap_angle,
)
from urts_motion.core.lipm_preview import LipmState, PreviewParams, preview_gains, servo_model, track_zmp
from urts_motion.core.path_smoothing import linear_interpolation, smooth_path
from urts_motion.core.walking import plan_walk, standing_feet

ROBOT = BipedParams()


@pytest.mark.parametrize("dt,horizon", [(0.005, 1.6), (0.01, 1.0), (0.004, 2.0)])
def test_preview_closed_loop_is_stable(dt, horizon):
    gains = preview_gains(PreviewParams(com_height=0.22, dt=dt, horizon=horizon))
    assert gains.spectral_radius < 1.0
    # The preview gains decay: far-future ZMP matters little.
    assert abs(gains.g_preview[-1]) < 1e-2 * abs(gains.g_preview[0])


def test_servo_model_is_exact_discretisation():
    a, b, c = servo_model(0.25, 0.01)
    jerk = 3.0
    x = np.zeros(3)
    for _ in range(100):
        x = a @ x + b[:, 0] * jerk
    t = 1.0
    assert np.allclose(x, [jerk * t**3 / 6, jerk * t**2 / 2, jerk * t])


def test_cart_table_zmp_tracks_reference(walking_model):
    pattern = plan_walk(walking_model, [[0.0, 0.0], [1.5, 0.0], [1.5, 1.0]])
    err = np.linalg.norm(pattern.zmp_cart_table - pattern.zmp_ref, axis=1)
    rms = float(np.sqrt(np.mean(err**2)))
    print(f"cart-table ZMP tracking RMS {rms * 1e3:.2f} mm, max {err.max() * 1e3:.1f} mm")
    assert rms < 0.005


def test_tracker_resumes_from_its_state():
    gains = preview_gains(PreviewParams(com_height=0.22))
    ref = np.column_stack([np.where(np.arange(600) > 200, 0.05, 0.0), np.zeros(600)])
    whole = track_zmp(gains, ref, LipmState.at_rest([0.0, 0.0]))
    head = track_zmp(gains, ref[:300], LipmState.at_rest([0.0, 0.0]))
    # Resuming at sample 150 with the same future gives the same CoM.
    tail = track_zmp(gains, ref[150:], head.state(150))
    assert np.allclose(tail.position, whole.position[150:], atol=1e-12)


def test_tracker_block_recursion_is_the_control_law():
    """track_zmp runs the loop block by block; step the law of the module
    docstring sample by sample from a moving start and compare."""
    gains = preview_gains(PreviewParams(com_height=0.22))
    rng = np.random.default_rng(4)
    k_total = 300  # more than two blocks and a partial one
    ref = np.cumsum(rng.normal(scale=2e-3, size=(k_total, 2)), axis=0)
    start = LipmState(rng.normal(scale=0.01, size=(3, 2)), rng.normal(scale=0.01, size=2))
    out = track_zmp(gains, ref, start)
    n = gains.params.preview_steps
    padded = np.vstack([ref, np.repeat(ref[-1:], n, axis=0)])
    x, err = start.x.copy(), start.error_sum.copy()
    for k in range(k_total):
        assert np.allclose(x[0], out.position[k], atol=1e-12) and np.allclose(x[2], out.acceleration[k], atol=1e-10)
        assert np.allclose(err, out.error_sum[k], atol=1e-12)
        err = err + gains.c[0] @ x - ref[k]
        u = -gains.g_integral * err - gains.g_state @ x - gains.g_preview @ padded[k + 1 : k + 1 + n]
        x = gains.a @ x + gains.b @ u[None]
    assert np.allclose(x, out.final.x, atol=1e-10) and np.allclose(err, out.final.error_sum, atol=1e-12)


def test_linear_interpolation_has_paper_length():
    pts = np.array([[0, 0], [1, 0], [1, 2], [3, 2]], float)
    dense = linear_interpolation(pts, 7)
    assert len(dense) == 7 * (len(pts) - 1) + 1
    assert np.allclose(dense[::7], pts)


def test_smoothed_path_keeps_ends_and_rounds_corner():
    path = smooth_path([[0, 0], [1, 0], [1, 1]], density=10)
    assert np.allclose(path.point_at(0.0), [0, 0]) and np.allclose(path.point_at(path.length), [1, 1])
    corner = np.min(np.linalg.norm(path.point_at(np.linspace(0, path.length, 2000)) - [1, 0], axis=1))
    assert 0.01 < corner < 0.15  # cut, not overshot: it stays inside the corner
    assert path.point_at(np.linspace(0, path.length, 2000))[:, 0].max() <= 1.0 + 1e-9


def _check_footholds(placed, params):
    # placed = [stance foot, swing foot's start, then one foothold per step]:
    # each step lands beside the previous foothold of the other foot.
    footholds = [placed[0]] + placed[2:]
    sides = [f.side for f in footholds]
    assert all(a != b for a, b in zip(sides, sides[1:])), "feet must alternate"
    for stance, swing in zip(footholds, footholds[1:]):
        dx, dy, dyaw = relative_pose(stance, swing)
        sign = 1.0 if swing.side == "left" else -1.0
        assert sign * dy >= params.min_lateral - 1e-9, "swing foot crossed to the stance side"
        assert polygon_gap(sole_corners(stance, ROBOT), sole_corners(swing, ROBOT)) >= params.min_gap - 1e-9
        assert -params.max_yaw_close - 1e-9 <= sign * dyaw <= params.max_yaw_open + 1e-9


def test_footholds_straight_path_alternate_at_l1():
    params = FootstepParams()
    path = smooth_path([[0, 0], [2, 0]])
    left, right = standing_feet([0, 0], 0.0, params.foot_spacing)
    steps = plan_footholds(path, left, right, params, ROBOT)
    _check_footholds(steps, params)
    sequence = [steps[0]] + steps[2:]
    for stance, swing in zip(sequence, sequence[1:]):
        dx, dy, _ = relative_pose(stance, swing)
        assert abs(abs(dy) - params.foot_spacing) < 1e-6  # L1 spacing exactly
        assert abs(dx) <= 2 * params.step_length + 1e-9
    assert np.allclose(0.5 * (steps[-1].position + steps[-2].position)[:2], [2, 0], atol=1e-9)  # ends side by side
    assert abs(steps[-1].yaw - steps[-2].yaw) < 1e-9


def test_footholds_through_a_90_degree_turn():
    params = FootstepParams()
    path = smooth_path([[0, 0], [1, 0], [1, 1]])
    left, right = standing_feet([0, 0], 0.0, params.foot_spacing)
    steps = plan_footholds(path, left, right, params, ROBOT)
    _check_footholds(steps, params)
    # Lateral spacing in the mean frame of each pair stays near L1 through the turn.
    sequence = [steps[0]] + steps[2:]
    for a, b in zip(sequence, sequence[1:]):
        mean_yaw = a.yaw + 0.5 * wrap_angle(b.yaw - a.yaw)
        d = b.position[:2] - a.position[:2]
        lateral = -np.sin(mean_yaw) * d[0] + np.cos(mean_yaw) * d[1]
        assert abs(abs(lateral) - params.foot_spacing) < 0.15 * params.foot_spacing
    assert abs(wrap_angle(steps[-1].yaw - np.pi / 2)) < 1e-6
    assert np.allclose(0.5 * (steps[-1].position + steps[-2].position)[:2], [1, 1], atol=1e-6)


def test_a_path_longer_than_the_default_step_cap_is_planned_to_its_end():
    params = FootstepParams()
    length = 1.2 * params.max_steps * params.step_length  # about 43 m: more steps than the fixed cap
    path = smooth_path(np.array([[0.0, 0.0], [length, 0.0]]), 10)
    left, right = standing_feet(np.zeros(2), 0.0, params.foot_spacing)
    steps = plan_footholds(path, left, right, params, ROBOT)
    assert len(steps) > params.max_steps
    assert steps[-1].position[0] == pytest.approx(length, abs=1e-6)
