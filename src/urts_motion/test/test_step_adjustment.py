"""Step adjustment (core.step_adjustment, walking.move_landing), each law against its closed form, without pybullet."""

import numpy as np
import pytest

from urts_motion.core.footsteps import make_foothold, step_is_safe, within_stride
from urts_motion.core.gait import ankle_of
from urts_motion.core.stabilizer import BodyModel, StabilizerOutput
from urts_motion.core.step_adjustment import (
    LandingWatch,
    StepAdjuster,
    StepAdjustmentParams,
    adjust_landing,
    fitted_landing,
    landing_ahead,
    predicted_dcm_error,
    yaw_to_world,
)
from urts_motion.core.walking import move_landing, plan_walk


@pytest.fixture(scope="module")
def walk(walking_model):
    return plan_walk(walking_model, np.array([[0.0, 0.0], [1.2, 0.0]]))


def test_predicted_dcm_error_integrates_the_dcm_dynamics():
    """xi' = omega (xi - p) with p held c off the reference, integrated numerically, against the closed form."""
    omega, horizon, dt = 6.9, 0.12, 1e-5
    xi, cop = np.array([0.03, -0.01]), np.array([0.0275, 0.004])
    x = xi.copy()
    for _ in range(int(round(horizon / dt))):
        x = x + dt * omega * (x - cop)
    np.testing.assert_allclose(predicted_dcm_error(xi, cop, omega, horizon), x, rtol=1e-4)
    # A centre of pressure on the DCM error holds it; none lets it grow by exp(omega T).
    np.testing.assert_allclose(predicted_dcm_error(xi, xi, omega, horizon), xi)
    np.testing.assert_allclose(predicted_dcm_error(xi, [0.0, 0.0], omega, horizon), xi * np.exp(omega * horizon))


def test_yaw_to_world_turns_the_pelvis_frame_by_its_yaw():
    np.testing.assert_allclose(yaw_to_world([1.0, 0.0], np.pi / 2), [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(yaw_to_world([0.3, -0.4], 0.0), [0.3, -0.4])


def fit_sixth_step(walking_model, walk, move, adjustment=StepAdjustmentParams(), following=True):
    """``fitted_landing`` of the walk's sixth step moved by ``move`` (xy, m), with the step after it unless
    ``following`` is False."""
    step, after = walk.timeline.steps[5], walk.timeline.steps[6].swing_to
    return fitted_landing(
        step.stance,
        step.swing_to,
        after if following else None,
        move,
        adjustment,
        walking_model.params.footsteps,
        walking_model.robot,
        walking_model.ground,
    )


def test_a_move_that_fits_is_taken_whole(walking_model, walk):
    step = walk.timeline.steps[5]
    landing, carried = fit_sixth_step(walking_model, walk, [-0.03, 0.005])
    np.testing.assert_allclose(landing.position[:2] - step.swing_to.position[:2], [-0.03, 0.005], atol=1e-12)
    np.testing.assert_allclose(carried, [-0.03, 0.0], atol=1e-12)  # the walk heads along +x


def test_a_move_beyond_the_legs_reach_keeps_what_fits_of_each_component(walking_model, walk):
    """Back and far out: the legs' reach takes most of the sideways part, the backward part stays; the landing
    is a step the footstep planner accepts, and so is the next step from it."""
    params, steps = walking_model.params.footsteps, walk.timeline.steps
    step, following = steps[5], steps[6].swing_to
    outward = -0.05 if step.swing_to.side == "right" else 0.05
    landing, carried = fit_sixth_step(walking_model, walk, [-0.03, outward])
    following = make_foothold(
        following.side, following.position[:2] + carried, following.yaw, following.path_s, walking_model.ground
    )
    move = landing.position[:2] - step.swing_to.position[:2]
    assert move[0] == pytest.approx(-0.03)
    assert 0.0 < move[1] / outward < 1.0
    for a, b in ((step.stance, landing), (landing, following)):
        assert step_is_safe(a, b, params, walking_model.robot) and within_stride(a, b, params, walking_model.robot)


def test_an_inward_move_onto_the_stance_foot_finds_none_that_fits(walking_model, walk):
    step = walk.timeline.steps[5]
    inward = 0.2 if step.swing_to.side == "right" else -0.2
    adjustment = StepAdjustmentParams(max_move=0.2, move_resolution=4)
    assert fit_sixth_step(walking_model, walk, [0.0, inward], adjustment, following=False) == (None, None)


def test_move_landing_keeps_the_past_lands_on_the_new_foothold_and_stays_smooth(walking_model, walk):
    step = walk.timeline.steps[5]
    t_move = step.t_land - 0.12
    landing, carried = fit_sixth_step(walking_model, walk, [-0.02, 0.01])
    moved = move_landing(walking_model, walk, t_move, landing, carried)
    k = walk.index_at(t_move)
    np.testing.assert_array_equal(moved.q[:k], walk.q[:k])
    side = step.swing_to.side
    k_land = moved.index_at(step.t_land)
    np.testing.assert_allclose(moved.gait.ankle[side][k_land], ankle_of(landing, walking_model.robot), atol=1e-9)
    np.testing.assert_array_equal([f.position for f in moved.footholds[:7]], [f.position for f in walk.footholds[:7]])
    later = np.array([f.position[:2] for f in moved.footholds[8:]]) - [f.position[:2] for f in walk.footholds[8:]]
    np.testing.assert_allclose(later, np.tile([-0.02, 0.0], (len(later), 1)), atol=1e-12)  # carried along the walk
    assert moved.footholds[7] is landing and moved.timeline.steps[6].stance is landing
    assert moved.timeline.steps[7].swing_from is landing and moved.timeline.steps[6].swing_to is moved.footholds[8]
    # No jump at the splice: the joint steps there are of the size of the plan's own.
    dq = np.abs(np.diff(moved.q[k - 5 : k + 5], axis=0)).max()
    assert dq < 2.0 * np.abs(np.diff(walk.q[k - 5 : k + 5], axis=0)).max() + 1e-4
    with pytest.raises(ValueError, match="moved already"):
        move_landing(walking_model, moved, t_move + 0.02, landing)
    with pytest.raises(ValueError, match="no step is in swing"):
        move_landing(walking_model, walk, step.t_start + 0.01, landing)


def _output(dcm_error, support="right"):
    zero = np.zeros(2)
    return StabilizerOutput(np.zeros(12), zero, {}, zero, np.asarray(dcm_error, float), zero, support, True)


def test_the_adjuster_decides_each_landing_once_and_only_past_the_deadband(walking_model, walk):
    step = walk.timeline.steps[5]
    support = "left" if step.swing_to.side == "right" else "right"
    t = step.t_land - StepAdjustmentParams().decision_lead + 0.001
    quiet = StepAdjuster(walking_model, walk, omega=6.9)
    assert quiet.update(t - 0.05, _output([0.02, 0.0], support)) is None  # before the decision time
    assert quiet.update(t, _output([0.0005, 0.0], support)) is None  # under the deadband: nothing moves
    assert quiet.update(t + 0.01, _output([-0.02, 0.0], support)) is None  # decided already
    assert quiet.pattern is walk and quiet.moves == []
    pushed = StepAdjuster(walking_model, walk, omega=6.9)
    adjusted = pushed.update(t, _output([-0.008, 0.0], support))
    ((t_move, index, move),) = pushed.moves
    assert index == 5 and adjusted is pushed.pattern
    expected = predicted_dcm_error([-0.008, 0.0], [0.0, 0.0], 6.9, pushed.watch.decided - t)  # the landing in q
    np.testing.assert_allclose(move, expected, atol=1e-9)  # backward by the predicted error, within reach


def _support_during(step):
    return "left" if step.swing_to.side == "right" else "right"


def test_the_landing_is_found_in_a_joint_reference_within_the_lead_only(walking_model, walk):
    """landing_ahead reads the landing off the joints (the controller has no timeline): the first sample at
    which the swing ankle is down again: within 10 ms of the timeline's t_land (the ankle's
    last 0.1 mm come slowly)."""
    body, step = BodyModel(walking_model.robot), walk.timeline.steps[5]
    support, lead = _support_during(step), StepAdjustmentParams().decision_lead
    landed = landing_ahead(body, walk.t, walk.q, step.t_land - 0.1, support, lead)
    assert step.t_land - 0.01 < landed <= step.t_land + 1e-9
    assert landing_ahead(body, walk.t, walk.q, step.t_land - lead - 0.05, support, lead) is None  # beyond the lead
    assert landing_ahead(body, walk.t, walk.q, step.t_land - 0.1, "double", lead) is None
    # a reference that ends before the landing does not find one
    k = walk.index_at(step.t_land - 0.08)
    assert landing_ahead(body, walk.t[:k], walk.q[:k], step.t_land - 0.1, support, lead) is None


def test_the_watch_asks_once_per_landing_for_the_predicted_error(walking_model, walk):
    body, step = BodyModel(walking_model.robot), walk.timeline.steps[5]
    support = _support_during(step)
    watch = LandingWatch(body, omega=6.9)
    t = step.t_land - 0.11
    request = watch.update(t, _output([-0.008, 0.002], support), walk.t, walk.q)
    assert request is not None and request.t == t
    expected = predicted_dcm_error([-0.008, 0.002], [0.0, 0.0], 6.9, request.landing_time - t)
    np.testing.assert_allclose(request.move, expected)
    assert watch.update(t + 0.01, _output([-0.02, 0.0], support), walk.t, walk.q) is None  # decided already
    assert LandingWatch(body, 6.9).update(t, _output([0.001, 0.0], support), walk.t, walk.q) is None  # deadband


def test_adjust_landing_moves_the_step_in_swing_in_the_pelvis_frame(walking_model):
    """The move comes in the pelvis' yaw-aligned frame: on a walk heading +y, "back" is -y in the pattern."""
    north = plan_walk(walking_model, np.array([[0.0, 0.0], [0.0, 1.2]]))
    step = north.timeline.steps[5]
    t_from = step.t_land - 0.1
    moved, applied, why = adjust_landing(walking_model, north, t_from, [-0.02, 0.0])
    assert why == "" and applied == pytest.approx([-0.02, 0.0], abs=1e-9)
    np.testing.assert_allclose(
        moved.timeline.steps[5].swing_to.position[:2] - step.swing_to.position[:2], [0.0, -0.02], atol=1e-9
    )
    np.testing.assert_array_equal(moved.q[: north.index_at(t_from)], north.q[: north.index_at(t_from)])
    assert adjust_landing(walking_model, moved, t_from + 0.02, [-0.02, 0.0])[2].endswith("moved already")
    assert adjust_landing(walking_model, north, step.t_start + 0.01, [-0.02, 0.0])[0] is None  # double support
