"""Controller assembly: observer + law + eq. (21) (+ Section IV.C) in closed loop with nonlinear plants."""

import math

import numpy as np
import pytest

from urts_common.robots import QuadrotorParams
from urts_control.core.agents import UavModel, thrust_axis
from urts_control.core.augmented_system import UnobservableError, agent_error_system
from urts_control.core.controller import JointTrackingController, UavTrackingController
from urts_control.core.design import DesignSpec, check_sampled_loop, design_gains

PERIOD = 0.01
PARAMS = QuadrotorParams()


def _uav_plant_step(model, state, command, disturbance, period, substeps=10):
    """Rigid-body quadrotor (body-rate dynamics) over one period with the command held, RK4."""

    def rhs(s):
        x, xd = s[:6], s[6:]
        u = np.concatenate((thrust_axis(*x[3:]) * command[0], command[1:]))
        return np.concatenate((xd, np.linalg.solve(model.mass_matrix(x), u - model.bias_forces(x, xd) - disturbance)))

    dt = period / substeps
    for _ in range(substeps):
        k1 = rhs(state)
        k2 = rhs(state + 0.5 * dt * k1)
        k3 = rhs(state + 0.5 * dt * k2)
        k4 = rhs(state + dt * k3)
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return state


def _uav_design(lqr_gains, mode="ftc", sensor_fault_rows=()):
    aug = agent_error_system(6, actuator_faults=mode == "ftc", sensor_fault_rows=sensor_fault_rows)
    q1 = [10, 10, 10, 300, 300, 300] * 2 + [1, 1, 1, 3, 3, 3]  # attitude loop faster than position
    return lqr_gains(aug, q1=q1, r=[0.1] * 6)


def _fly(controller, seconds, target, disturbance=np.zeros(6), start=None, yaw_ref=0.0):
    plant = UavModel(PARAMS, "rigid_body")
    state = np.zeros(12) if start is None else start
    outputs = []
    for _ in range(int(seconds / PERIOD)):
        out = controller.step(state[:6], state[6:], target, np.zeros(3), np.zeros(3), yaw_ref)
        outputs.append(out)
        state = _uav_plant_step(plant, state, out.command, disturbance, PERIOD)
    return state, outputs


def test_uav_reaches_the_setpoint_and_hovers_on_its_weight(lqr_gains):
    controller = UavTrackingController(UavModel(PARAMS), _uav_design(lqr_gains), PERIOD)
    state, outputs = _fly(controller, 12.0, np.array([0.5, -0.3, 1.0]), yaw_ref=0.4)
    np.testing.assert_allclose(state[:3], [0.5, -0.3, 1.0], atol=2e-3)
    assert state[5] == pytest.approx(0.4, abs=2e-3)
    assert outputs[-1].command[0] == pytest.approx(PARAMS.mass * PARAMS.gravity, rel=1e-3)


def test_uav_ftc_estimates_a_constant_actuator_fault_in_input_units(lqr_gains):
    disturbance = np.array([0.5, 0.0, 2.0, 0.0, 0.0, 0.02])  # d1 of eq. (10): N and N m
    controller = UavTrackingController(UavModel(PARAMS), _uav_design(lqr_gains), PERIOD)
    start = np.zeros(12)
    start[2] = 1.0
    state, outputs = _fly(controller, 8.0, np.array([0.0, 0.0, 1.0]), disturbance, start)
    np.testing.assert_allclose(outputs[-1].actuator_fault, disturbance, atol=2e-3)
    np.testing.assert_allclose(state[:3], [0, 0, 1.0], atol=2e-3)


def test_uav_yaw_error_is_wrapped(lqr_gains):
    """Measured yaw -pi + 0.01 against a reference of pi - 0.01 is a 0.02 rad error, not 2 pi."""
    controller = UavTrackingController(UavModel(PARAMS), _uav_design(lqr_gains), PERIOD)
    pose = np.array([0, 0, 1.0, 0, 0, -math.pi + 0.01])
    out = controller.step(pose, np.zeros(6), np.array([0, 0, 1.0]), np.zeros(3), np.zeros(3), math.pi - 0.01)
    assert abs(out.command[3]) < 0.5 and out.state_estimate[5] == pytest.approx(math.pi + 0.01, abs=1e-9)


def test_uav_free_fall_command_is_guarded_and_marked(lqr_gains):
    """A reference far below asks for f_z < 0; the guard keeps a positive lift and flags the position DOFs."""
    controller = UavTrackingController(UavModel(PARAMS), _uav_design(lqr_gains), PERIOD)
    out = controller.step(
        np.array([0, 0, 10.0, 0, 0, 0]), np.zeros(6), np.array([0, 0, 0.0]), np.zeros(3), np.array([0, 0, -30.0]), 0.0
    )
    assert out.guarded
    assert out.command[0] >= controller.guard.min_lift - 1e-9
    # z is 10 m high and the lift cannot go below min_lift: integrating further would deepen the clip
    np.testing.assert_array_equal(controller.pid.integrator.frozen, [False, False, True, False, False, False])


class _UnitMass:
    """x'' = u: a fully actuated agent with M = I, H = 0, for the anti-windup test."""

    n_dof = 1

    def mass_matrix(self, x):
        return np.eye(1)

    def bias_forces(self, x, xd):
        return np.zeros(1)


def _saturated_step_overshoot(lqr_gains, anti_windup):
    aug = agent_error_system(1, actuator_faults=False, sensor_fault_rows=())
    design = lqr_gains(aug, q1=[10, 10, 1], r=[0.1])
    controller = JointTrackingController(_UnitMass(), design, PERIOD, effort_limit=0.5, anti_windup=anti_windup)
    x, xd, trace = 0.0, 0.0, []
    for _ in range(3000):
        out = controller.step([x], [xd], [1.0], [0.0], [0.0])
        u = out.command[0]
        x, xd = x + PERIOD * xd + 0.5 * PERIOD**2 * u, xd + PERIOD * u
        trace.append(x)
    return max(trace) - 1.0, trace[-1], out


def test_anti_windup_cuts_the_overshoot_after_saturation(lqr_gains):
    """A 1 m step with |u| <= 0.5: conditional integration settles; without it the integral winds up."""
    with_aw, final_aw, out = _saturated_step_overshoot(lqr_gains, True)
    without_aw, _, _ = _saturated_step_overshoot(lqr_gains, False)
    assert final_aw == pytest.approx(1.0, abs=1e-3) and not out.saturated.any()
    assert with_aw < 0.5 * without_aw


def test_reference_feedforward_tracks_like_the_estimated_one(lqr_gains):
    design = _uav_design(lqr_gains)
    results = []
    for feedforward in ("estimated", "reference"):
        controller = UavTrackingController(UavModel(PARAMS), design, PERIOD, feedforward=feedforward)
        state, _ = _fly(controller, 10.0, np.array([0.3, 0.3, 0.8]))
        results.append(state[:3])
    np.testing.assert_allclose(results[0], [0.3, 0.3, 0.8], atol=2e-3)
    np.testing.assert_allclose(results[1], [0.3, 0.3, 0.8], atol=2e-3)


def test_period_too_long_for_the_gains_is_refused(lqr_gains):
    design = _uav_design(lqr_gains)
    assert check_sampled_loop(design, PERIOD) < 1.0
    with pytest.raises(ValueError, match="too long"):
        check_sampled_loop(design, 0.5)


def test_unobservable_spec_is_refused_with_its_cause():
    spec = DesignSpec(n_dof=1, sensor_fault_rows=(0,))  # a bias on the int e row
    with pytest.raises(UnobservableError, match="int e"):
        spec.error_system()


def test_design_key_changes_with_what_changes_the_gains():
    base = DesignSpec(n_dof=2)
    assert base.key() == DesignSpec(n_dof=2).key()
    assert base.key() != DesignSpec(n_dof=2, mode="baseline").key()
    assert base.key() != DesignSpec(n_dof=2, q2=2.0).key()
    assert base.key() != DesignSpec(n_dof=2, sensor_fault_rows=(2,)).key()


def test_design_is_cached_on_disk(tmp_path):
    spec = DesignSpec(n_dof=1, sensor_fault_rows=(1,), q1=(1.0, 10.0, 1.0), r=(0.1,))
    first = design_gains(spec, cache_dir=tmp_path)
    again = design_gains(spec, cache_dir=tmp_path)
    assert not first.from_cache and again.from_cache
    np.testing.assert_array_equal(first.K, again.K)
    np.testing.assert_array_equal(first.L, again.L)
    assert again.hinf_norm <= again.rho * (1 + 1e-4)
    assert len(list(tmp_path.glob("design_*.npz"))) == 1


def test_reference_yaw_goes_on_the_branch_of_the_measured_yaw():
    from urts_control.core.controller import yaw_on_branch

    turned = 2.0 * np.pi + 0.3  # the vehicle has turned once round (velocity-integrated yaw, eq. (9))
    window = np.array([0.3, 0.5, np.pi - 0.05, -np.pi + 0.05])  # wrapped, as a quaternion gives it
    on_branch = yaw_on_branch(window, turned)
    np.testing.assert_allclose(on_branch[:2], [turned, turned + 0.2])
    assert np.all(np.diff(on_branch) > 0)  # still continuous across +-pi
    assert yaw_on_branch([3.0], -3.1)[0] == pytest.approx(3.0 - 2.0 * np.pi)  # nearest branch, either way
