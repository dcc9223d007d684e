"""H-infinity synthesis (corrected Theorem 1): named solver, stability, LMI residual, independent norm <= rho."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from urts_control.core.augmented_system import agent_error_system
from urts_control.core.lmi import MARGIN, closed_loop, full_closed_loop, noise_matrix
from urts_control.core.synthesis import InfeasibleSynthesisError, synthesize

Q1 = np.diag([1.0, 10.0, 1.0])
R = np.array([[0.1]])


@pytest.fixture(scope="module")
def ftc_system():
    # one DOF, y = [int e, e + f2, de], actuator fault on the input: N = 3 + 3 + 3
    return agent_error_system(1, np.eye(3), p1=3, p2=3, h=0.01, sensor_fault_rows=(1,))


@pytest.fixture(scope="module")
def ftc_result(ftc_system):
    return synthesize(ftc_system, Q1=Q1, R=R, solver="CLARABEL")


def _dense_sweep_peak(A, B, C, points=1500):
    """sigma_max of C (jw - A)^-1 B on a log grid spanning the poles: a lower bound on the norm."""
    magnitudes = np.abs(np.linalg.eigvals(A))
    omegas = np.concatenate(
        [[0.0], np.logspace(np.log10(magnitudes.min()) - 2, np.log10(magnitudes.max()) + 2, points)]
    )
    pencils = 1j * omegas[:, None, None] * np.eye(A.shape[0]) - A
    responses = C @ np.linalg.solve(pencils, np.broadcast_to(B, (len(omegas),) + B.shape))
    return float(np.max(np.linalg.svd(responses, compute_uv=False)[:, 0]))


def test_synthesis_names_its_solver_and_is_verified(ftc_result):
    r = ftc_result
    assert r.solver == "CLARABEL" and r.status == "verified"
    print(
        f"rho {r.rho:.6g}, Hamiltonian norm {r.hinf_norm:.6g}, sweep {r.hinf_sweep_peak:.6g}, "
        f"residual {r.lmi_residual:.3g}, solve {r.solve_time_s:.3f} s"
    )
    assert r.K.shape == (1, 9) and r.L.shape == (9, 3)


def test_closed_loop_is_stable_where_the_formulation_claims(ftc_system, ftc_result):
    r = ftc_result
    A_t, _, _ = closed_loop(ftc_system, r.K, r.L, r.Q1, r.Q2, r.R, noise_matrix(3, r.measurement_noise))
    eigs = np.linalg.eigvals(A_t)
    assert np.max(eigs.real) < -1e-3
    np.testing.assert_allclose(np.sort_complex(eigs), np.sort_complex(r.closed_loop_eigs))
    # observer poles inside the requested disk
    assert np.max(np.abs(np.linalg.eigvals(ftc_system.A - r.L @ ftc_system.C))) <= r.observer_pole_radius * (1 + 1e-6)
    # closed loop (19) in [x_bar; e_hat]: the stabilised loop plus the fault model's modes at 0, which no K moves
    A_tilde, _ = full_closed_loop(ftc_system, r.K, r.L)
    full = np.linalg.eigvals(A_tilde)
    at_zero = np.abs(full) < 1e-3 * np.max(np.abs(full))
    assert at_zero.sum() == ftc_system.n_states - 3
    assert np.max(full[~at_zero].real) < 0


def test_riccati_like_inequality_holds_with_the_margin(ftc_result):
    assert ftc_result.lmi_residual <= -0.5 * MARGIN


def test_independent_hinf_norm_is_at_most_rho(ftc_system, ftc_result):
    r = ftc_result
    A_t, G_t, C_z = closed_loop(ftc_system, r.K, r.L, r.Q1, r.Q2, r.R, noise_matrix(3, r.measurement_noise))
    sweep = _dense_sweep_peak(A_t, G_t, C_z)
    assert sweep <= r.rho * (1 + 1e-4)
    assert r.hinf_norm <= r.rho * (1 + 1e-4)
    assert r.hinf_sweep_peak <= r.hinf_norm * (1 + 1e-5) and sweep <= r.hinf_norm * (1 + 1e-5)
    assert r.hinf_norm > 0.5 * r.rho  # the certificate is not vacuous


def test_constant_faults_are_cancelled_and_estimated(ftc_system, ftc_result):
    """Linear closed loop (16)-(18) with a constant actuator fault and a constant sensor bias: e -> 0, F_hat -> F."""
    aug, r = ftc_system, ftc_result
    x0 = np.zeros(aug.n_states)
    x0[1] = 0.2  # initial error
    x0[aug.f1] = 0.5  # constant actuator fault window
    x0[aug.f2] = -0.1  # constant sensor bias window

    def rhs(_, s):
        x, xhat = s[: aug.n_states], s[aug.n_states :]
        u = r.K @ xhat
        return np.concatenate((aug.A @ x + aug.B @ u, aug.A @ xhat + aug.B @ u + r.L @ (aug.C @ x - aug.C @ xhat)))

    slowest = -np.max(ftc_result.closed_loop_eigs.real)
    sol = solve_ivp(
        rhs, (0.0, 25.0 / slowest), np.concatenate((x0, np.zeros(aug.n_states))), method="LSODA", rtol=1e-9, atol=1e-11
    )
    x, xhat = sol.y[: aug.n_states, -1], sol.y[aug.n_states :, -1]
    np.testing.assert_allclose(x[aug.plant], 0.0, atol=1e-5)
    np.testing.assert_allclose(xhat[aug.f1], 0.5, atol=1e-5)
    np.testing.assert_allclose(xhat[aug.f2], -0.1, atol=1e-5)


def test_prescribed_rho_above_the_optimum_is_met_and_below_it_is_infeasible(ftc_system, ftc_result):
    relaxed = synthesize(ftc_system, Q1=Q1, R=R, rho=2 * ftc_result.rho)
    # rho enters step 2 as a bound on the minimised level: the certificate is at most the prescribed rho
    assert relaxed.rho <= 2 * ftc_result.rho and relaxed.hinf_norm <= relaxed.rho * (1 + 1e-4)
    with pytest.raises(InfeasibleSynthesisError, match="not achievable"):
        synthesize(ftc_system, Q1=Q1, R=R, rho=0.5 * ftc_result.rho)


def test_weighting_fault_states_is_refused_with_the_reason(ftc_system):
    Q = np.eye(ftc_system.n_states)
    with pytest.raises(InfeasibleSynthesisError, match="eigenvalue 0 and no K moves them"):
        synthesize(ftc_system, Q1=Q)


def test_baseline_without_fault_states_bisects_rho_and_verifies():
    """d3 enters the plant block directly (no F1): step 1 depends on rho, which is bisected."""
    aug = agent_error_system(1, actuator_faults=False, sensor_fault_rows=())
    r = synthesize(aug, Q1=Q1, R=R)
    assert r.status == "verified" and r.hinf_norm <= r.rho * (1 + 1e-4)
    assert np.max(r.closed_loop_eigs.real) < 0
    with pytest.raises(InfeasibleSynthesisError):
        synthesize(aug, Q1=Q1, R=R, rho=0.9 * r.rho)


def test_observer_decay_rate_moves_every_observer_pole_left_of_minus_beta(ftc_system, ftc_result):
    slowest_free = np.max(np.linalg.eigvals(ftc_system.A - ftc_result.L @ ftc_system.C).real)
    beta = 10.0
    assert slowest_free > -beta  # without the bound the H-infinity objective leaves a slow fault-estimate pole
    r = synthesize(
        ftc_system,
        Q1=np.diag([10.0, 100.0, 1.0]),
        R=np.array([[1e-3]]),
        measurement_noise=2e-3,
        observer_pole_radius=1000.0,
        observer_decay_rate=beta,
    )
    assert r.status == "verified" and r.observer_decay_rate == beta
    assert np.max(np.linalg.eigvals(ftc_system.A - r.L @ ftc_system.C).real) <= -beta * (1 - 1e-6)
    assert r.hinf_norm <= r.rho * (1 + 1e-4)
