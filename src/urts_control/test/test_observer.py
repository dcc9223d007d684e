"""Observer (28) and law (18) at the control period: exact ZOH, integral state, anti-windup, sampled loop."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from urts_control.core.augmented_system import agent_error_system
from urts_control.core.observer import (
    DiscreteObserver,
    ErrorIntegrator,
    sampled_loop_spectral_radius,
    windup_mask,
    zoh,
)

RNG = np.random.default_rng(7)


def test_discrete_observer_is_the_continuous_observer_under_a_held_input(lqr_gains):
    """One step equals integrating eq. (28) for T with u_fb and y constant."""
    aug = agent_error_system(2, sensor_fault_rows=(2,))
    design = lqr_gains(aug)
    period = 0.02
    observer = DiscreteObserver.from_continuous(aug.A, aug.B, aug.C, design.L, period)
    x0, u, y = RNG.normal(size=aug.n_states), RNG.normal(size=aug.n_inputs), RNG.normal(size=aug.n_outputs)
    rhs = lambda _, x: aug.A @ x + aug.B @ u + design.L @ (y - aug.C @ x)
    exact = solve_ivp(rhs, (0.0, period), x0, method="Radau", rtol=1e-11, atol=1e-12).y[:, -1]
    np.testing.assert_allclose(observer.step(x0, u, y), exact, rtol=1e-7, atol=1e-9)


def test_zoh_stays_stable_where_forward_euler_diverges(lqr_gains):
    aug = agent_error_system(1, sensor_fault_rows=(1,))
    design = lqr_gains(aug)
    error_dynamics = aug.A - design.L @ aug.C
    assert np.max(np.linalg.eigvals(error_dynamics).real) < 0
    period = 0.05
    observer = DiscreteObserver.from_continuous(aug.A, aug.B, aug.C, design.L, period)
    euler = np.eye(aug.n_states) + period * error_dynamics
    assert np.max(np.abs(np.linalg.eigvals(observer.transition))) < 1.0
    assert np.max(np.abs(np.linalg.eigvals(euler))) > 1.0
    np.testing.assert_allclose(observer.transition, expm(error_dynamics * period), rtol=1e-10, atol=1e-12)


def test_sampled_loop_tends_to_the_continuous_loop_as_the_period_shrinks(lqr_gains):
    aug = agent_error_system(1, sensor_fault_rows=(1,))
    design = lqr_gains(aug)
    p = aug.plant
    continuous = np.concatenate(
        [
            np.linalg.eigvals(aug.A[p, p] + aug.B[p] @ design.K[:, p]),
            np.linalg.eigvals(aug.A - design.L @ aug.C),
        ]
    )
    slowest = np.max(continuous.real)
    exogenous = slice(aug.f1.start, aug.n_states)
    for period in (1e-3, 1e-2):
        radius = sampled_loop_spectral_radius(aug.A, aug.B, aug.C, design.K, design.L, period, exogenous)
        assert radius == pytest.approx(np.exp(slowest * period), rel=1e-3)
    assert sampled_loop_spectral_radius(aug.A, aug.B, aug.C, design.K, design.L, 0.5, exogenous) > 1.0


def test_observer_and_law_estimate_constant_faults_in_the_sampled_loop(lqr_gains):
    """ZOH plant (16) with a constant actuator fault and a sensor bias: the estimates converge and e -> 0."""
    aug = agent_error_system(2, sensor_fault_rows=(2, 3))  # position sensors of both DOFs faulted
    design = lqr_gains(aug)
    period = 0.01
    observer = DiscreteObserver.from_continuous(aug.A, aug.B, aug.C, design.L, period)
    p = aug.plant
    plant_step, plant_input = zoh(aug.A[p, p], aug.B[p], period)
    actuator_fault, sensor_bias = np.array([0.8, -0.5]), np.array([0.2, -0.1])
    e = np.array([0.0, 0.0, 0.3, -0.2, 0.0, 0.0])
    estimate = np.zeros(aug.n_states)
    estimate[p] = aug.C[:, p].T @ aug.C[:, p] @ e  # measured plant part, faults unknown
    u = design.K @ estimate
    for _ in range(3000):
        e = plant_step @ e + plant_input @ (u + actuator_fault)
        y = aug.C[:, p] @ e
        y[[2, 3]] += sensor_bias
        estimate = observer.step(estimate, u, y)
        u = design.K @ estimate
    np.testing.assert_allclose(aug.C1 @ estimate[aug.f1], actuator_fault, atol=1e-6)
    np.testing.assert_allclose(estimate[aug.f2][:2], sensor_bias, atol=1e-6)
    np.testing.assert_allclose(e, 0.0, atol=1e-4)  # the slowest closed-loop pole is the integral one


def test_integrator_is_trapezoidal_and_freezes_per_dof():
    integrator = ErrorIntegrator(2, period=0.1)
    for k in range(11):
        value = integrator.update(np.array([k * 0.1, 1.0]))
    np.testing.assert_allclose(value, [0.5, 1.0])  # int_0^1 t dt, int_0^1 1 dt: exact for affine errors
    integrator.frozen = np.array([True, False])
    value = integrator.update(np.array([1.1, 1.0])).copy()
    np.testing.assert_allclose(value, [0.5, 1.1])
    integrator.frozen[:] = False
    np.testing.assert_allclose(integrator.update(np.zeros(2), increment=np.array([0.25, -0.1])), [0.75, 1.0])


def test_windup_mask_only_stops_integration_that_deepens_saturation():
    commanded = np.array([5.0, 5.0, -5.0, 1.0])
    realized = np.array([2.0, 2.0, -2.0, 1.0])  # the first three are clipped
    push = np.array([1.0, -1.0, -0.5, 3.0])  # K_I,ii e_i: direction the integral moves u_fb
    np.testing.assert_array_equal(windup_mask(commanded, realized, push), [True, False, True, False])
