"""The balance stabilizer's laws (core.stabilizer), each against its closed form, without pybullet."""

import numpy as np
import pytest

from urts_motion.core.stabilizer import (
    BalanceStabilizer,
    BodyModel,
    apply_ankle_offset,
    clip_to_polygon,
    dcm,
    desired_zmp,
    shift_pelvis,
    sole_attitude_error,
    support_of,
    support_point,
)


@pytest.fixture(scope="module")
def standing(walking_model):
    """A straight walk's pattern: sample 0 stands in double support; some later sample is in right stance."""
    from urts_motion.core.gait import RIGHT_STANCE
    from urts_motion.core.walking import plan_walk

    pattern = plan_walk(walking_model, np.array([[0.0, 0.0], [0.6, 0.0]]))
    k_right = int(np.nonzero(pattern.gait.support == RIGHT_STANCE)[0][10])
    return pattern, k_right


def test_dcm_is_position_plus_velocity_over_omega():
    np.testing.assert_allclose(dcm([0.1, -0.2], [0.7, 1.4], 7.0), [0.2, 0.0], atol=1e-15)


def test_desired_zmp_makes_the_dcm_error_decay_at_the_gain():
    """LIPM x'' = omega^2 (x - p) with p = p_d from the DCM error: xi_e(t) = xi_e(0) exp(-k t)."""
    omega, k, dt = 6.7, 4.0, 1e-4
    x, v = 0.02, 0.0  # reference at rest at 0 with its ZMP at 0
    xi0 = dcm(x, v, omega)
    for _ in range(int(0.5 / dt)):
        p = desired_zmp(0.0, dcm(x, v, omega), omega, k)
        v += dt * omega**2 * (x - p)
        x += dt * v
    assert dcm(x, v, omega) == pytest.approx(xi0 * np.exp(-k * 0.5), rel=1e-3)


def test_clip_to_polygon_keeps_inside_points_and_projects_outside_ones_on_the_nearest_edge():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    np.testing.assert_allclose(clip_to_polygon([0.3, 0.6], square), [0.3, 0.6])
    np.testing.assert_allclose(clip_to_polygon([1.5, 0.4], square), [1.0, 0.4])
    np.testing.assert_allclose(clip_to_polygon([-1.0, 2.0], square), [0.0, 1.0])


def test_support_follows_the_reference_feet(standing, walking_model):
    pattern, k_right = standing
    body = BodyModel(walking_model.robot)
    assert support_of(body.state(pattern.q[0])) == "double"
    assert support_of(body.state(pattern.q[k_right])) == "right"


def test_shift_pelvis_moves_the_com_over_the_feet_by_about_the_shift(standing, walking_model):
    """About: dCoM/dpelvis, measured standing, varies by ~10 % over a gait (docs/motion.md)."""
    pattern, k_right = standing
    body, robot = BodyModel(walking_model.robot), walking_model.robot
    q = pattern.q[k_right]
    before = body.state(q)
    np.testing.assert_allclose(shift_pelvis(robot, before, [0.0, 0.0], walking_model.com_gain), q, atol=1e-12)
    after = body.state(shift_pelvis(robot, before, [0.01, -0.005], walking_model.com_gain))
    moved = (after.com[:2] - support_point(after, "right", robot)) - (
        before.com[:2] - support_point(before, "right", robot)
    )
    np.testing.assert_allclose(moved, [0.01, -0.005], rtol=0.15)
    # the swing foot keeps its place relative to the stance foot
    np.testing.assert_allclose(
        after.ankles["left"] - after.ankles["right"], before.ankles["left"] - before.ankles["right"], atol=1e-9
    )


def test_a_robot_that_follows_its_reference_gets_no_correction(standing, walking_model):
    pattern, _ = standing
    stabilizer = BalanceStabilizer.for_walking(walking_model)
    for q in pattern.q[:400:2]:
        out = stabilizer.step(q, q)
    np.testing.assert_allclose(out.q, pattern.q[398], atol=1e-12)
    assert np.abs(out.dcm_error).max() < 1e-12 and out.capturable


def test_a_com_ahead_of_the_reference_asks_the_zmp_forward_and_the_stance_ankle_presses_the_toes(
    standing, walking_model
):
    """Right stance, the robot tipped forward by 0.02 rad about the stance foot: the CoM is ahead, so the DCM
    error and the desired ZMP point forward; with the measured ZMP at the sole centre, the stance ankle's pitch
    offset grows (toes pressed down: foot damping control); the swing ankle's only levels its sole (pitched back,
    no roll)."""
    pattern, k = standing
    stabilizer = BalanceStabilizer.for_walking(walking_model)
    params = stabilizer.params
    body = BodyModel(walking_model.robot)
    q = pattern.q[k]
    sole = support_point(body.state(q, 0.0, 0.02), "right", walking_model.robot)
    for _ in range(5):
        out = stabilizer.step(q, q, (0.0, 0.02), measured_zmp=sole)
    assert out.support == "right"
    assert out.com_error[0] > 0.003 and abs(out.com_error[1]) < 1e-3
    assert out.dcm_error[0] > 0.003
    assert out.desired_zmp[0] == pytest.approx((1 + params.dcm_gain / stabilizer.omega) * out.dcm_error[0], rel=1e-6)
    assert out.ankle_offset["right"][0] > 0.0 and abs(out.ankle_offset["right"][1]) < 1e-6
    assert out.ankle_offset["left"][0] < 0.0 and abs(out.ankle_offset["left"][1]) < 1e-6
    assert out.q[10] > q[10]  # r_ankle_pitch


def test_a_dcm_error_beyond_the_sole_is_reported_not_capturable(standing, walking_model):
    pattern, k = standing
    stabilizer = BalanceStabilizer.for_walking(walking_model)
    q = pattern.q[k]
    out = stabilizer.step(q, q, (0.25, 0.0))  # rolled 14 deg to the right over the stance foot's edge
    assert not out.capturable
    half_width = walking_model.robot.foot_width / 2 - stabilizer.params.zmp_margin
    assert out.desired_zmp[1] == pytest.approx(-half_width, abs=1e-9)


def test_an_ankle_offset_turns_its_sole_about_the_same_axis(standing, walking_model):
    """sole_attitude_error's (pitch, roll) are in the ankle offsets' order and units: an offset of 0.01 rad turns
    the sole by 0.01 rad about its own axis, to within the cosine of the other ankle joint's angle."""
    pattern, k = standing
    body = BodyModel(walking_model.robot)
    q = pattern.q[k]
    for side, (pitch, roll) in (("left", (0.01, 0.0)), ("right", (0.0, -0.01))):
        turned = apply_ankle_offset(q, {side: np.array([pitch, roll])})
        error = sole_attitude_error(body.state(q).foot_rotations[side], body.state(turned).foot_rotations[side])
        np.testing.assert_allclose(error, [pitch, roll], atol=1e-3)


def test_a_swing_sole_tilted_with_the_pelvis_is_turned_level_in_the_world(standing, walking_model):
    """Right stance, the pelvis rolled 0.03 rad and pitched -0.02 rad: the swing (left) sole, held by its joints,
    is tilted with it. The swing ankle's offset turns it back to level in the world (each period's measured joints
    are the last command, as a servo that tracks), at the law's rate; the stance ankle gets none of it."""
    pattern, k = standing
    stabilizer = BalanceStabilizer.for_walking(walking_model)
    params = stabilizer.params
    body = BodyModel(walking_model.robot)
    q_ref, tilt = pattern.q[k], (0.03, -0.02)
    level = body.state(q_ref).foot_rotations["left"]

    def sole_tilt(q):
        return sole_attitude_error(level, body.state(q, *tilt).foot_rotations["left"])

    q = q_ref
    before = sole_tilt(q)
    np.testing.assert_allclose(before, [-0.02, 0.03], atol=1e-3)
    out = stabilizer.step(q_ref, q, tilt)
    np.testing.assert_allclose(out.ankle_offset["left"], -params.period * params.swing_level_gain * before)
    for _ in range(50):  # 0.5 s: the tilt decays as (1 - period * gain)^n
        q = out.q
        out = stabilizer.step(q_ref, q, tilt)
    assert out.support == "right"
    assert np.abs(sole_tilt(out.q)).max() < 1e-4
    np.testing.assert_allclose(out.ankle_offset["left"], [0.02, -0.03], atol=2e-3)  # about the tilt, undone
    np.testing.assert_array_equal(out.ankle_offset["right"], [0.0, 0.0])


def test_in_double_support_a_tilted_pelvis_levels_no_sole(standing, walking_model):
    pattern, _ = standing
    stabilizer = BalanceStabilizer.for_walking(walking_model)
    out = stabilizer.step(pattern.q[0], pattern.q[0], (0.03, -0.02))
    assert out.support == "double"
    for side in ("left", "right"):
        np.testing.assert_array_equal(out.ankle_offset[side], [0.0, 0.0])
