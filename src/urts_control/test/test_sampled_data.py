"""Sampled-data certification (issue 14, items 4-5): discrete H-infinity norm and the loop as it runs."""

from pathlib import Path

import numpy as np
import pytest

from urts_control.core.augmented_system import agent_error_system
from urts_control.core.controller import ObserverPid
from urts_control.core.design import design_gains
from urts_control.core.hinf import UnstableSystemError
from urts_control.core.lmi import closed_loop, noise_matrix
from urts_control.core.observer import sampled_loop, zoh
from urts_control.core.sampled_data import (
    certify_design,
    discrete_hinf_norm,
    discrete_hinf_norm_pencil,
    fault_rate_offsets,
    peak_gain_unit_circle,
    unit_circle_gain,
)
from urts_control.core.verification import HINF_RTOL
from urts_control.simulate import load_spec

SPECS = Path(__file__).resolve().parents[1] / "specs"
PERIOD = 0.01
NOISE = 1e-3


@pytest.mark.parametrize("pole", [0.9, -0.7, 0.3])
def test_first_order_norm_is_its_closed_form(pole):
    """G(z) = c b / (z - a) peaks at z = sign(a): |c b| / (1 - |a|), at theta 0 (a > 0) or pi (a < 0)."""
    b, c = 2.0, -0.5
    exact = abs(b * c) / (1 - abs(pole))
    A, B, C = np.array([[pole]]), np.array([[b]]), np.array([[c]])
    norm = discrete_hinf_norm(A, B, C, rtol=1e-9)
    assert norm.value == pytest.approx(exact, rel=1e-8)
    assert norm.sweep_peak == pytest.approx(exact, rel=1e-12)
    assert norm.peak_frequency == (0.0 if pole > 0 else pytest.approx(np.pi))
    assert discrete_hinf_norm_pencil(A, B, C, rtol=1e-9) == pytest.approx(exact, rel=1e-8)


def test_pencil_bisection_and_unit_circle_sweep_agree_on_a_lightly_damped_mimo_system():
    rng = np.random.default_rng(11)
    n = 8
    basis = rng.standard_normal((n, n))
    poles = [0.995 * np.exp(1j * 0.3), 0.9 * np.exp(1j * 2.0), 0.97 * np.exp(1j * 0.05), 0.6 * np.exp(1j * 2.9)]
    blocks = np.zeros((n, n))
    for k, p in enumerate(poles):  # real 2 x 2 blocks with eigenvalues p, conj(p)
        blocks[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = [[p.real, p.imag], [-p.imag, p.real]]
    A = basis @ blocks @ np.linalg.inv(basis)
    B, C = rng.standard_normal((n, 3)), rng.standard_normal((2, n))
    bisection = discrete_hinf_norm_pencil(A, B, C, rtol=1e-9)
    peak, theta = peak_gain_unit_circle(A, B, C)
    plain = np.max(unit_circle_gain(A, B, C, np.linspace(0.0, np.pi, 200001)))  # uniform grid, no refinement
    assert peak <= bisection * (1 + 1e-9)
    assert peak == pytest.approx(bisection, rel=1e-7)
    assert plain <= bisection * (1 + 1e-9) and plain == pytest.approx(bisection, rel=1e-4)
    assert theta == pytest.approx(0.3, abs=0.02)  # the resonance nearest the unit circle


def test_zoh_of_a_resonance_tends_to_the_continuous_norm():
    """Held input, sampled output: G_d(e^{j w T}) -> G(j w) as T -> 0, so the norms meet at rate O(w T)."""
    w0, zeta = 7.0, 0.1
    A = np.array([[0.0, 1.0], [-(w0**2), -2 * zeta * w0]])
    B, C = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])
    exact = 1 / (2 * zeta * np.sqrt(1 - zeta**2) * w0**2)
    for period in (1e-2, 1e-3):
        phi, gamma = zoh(A, B, period)
        norm = discrete_hinf_norm(phi, gamma, C, period, rtol=1e-9)
        assert norm.value == pytest.approx(exact, rel=w0 * period)
        assert norm.peak_frequency == pytest.approx(w0 * np.sqrt(1 - 2 * zeta**2), rel=w0 * period)


def test_a_pole_on_the_unit_circle_is_refused():
    with pytest.raises(UnstableSystemError):
        discrete_hinf_norm(np.array([[1.0]]), np.eye(1), np.eye(1))


def _run_with_the_runtime_observer(aug, design, steps, noise_row=None, held_disturbance=False, fault_rate=0.0):
    """The 100 Hz loop with ObserverPid (the controller's own code) on the exact plant; z_k per period.

    The plant state is [e; f; f'] with f'' = 0, the actuator fault entering with u (eq. (24)); the noise is
    NOISE sin(theta k) on measurement row ``noise_row``; a held disturbance d3_k = sin(theta k) enters with u
    (the baseline's v). The true fault window F1 = [f(t_k), f(t_k - h), ...] is rebuilt from f and f'.
    """
    n, theta = aug.n_dof, 0.7
    plant = np.zeros((5, 5))
    plant[:3, :3], plant[:3, 3:4], plant[3, 4] = aug.A[aug.plant, aug.plant], aug.B[aug.plant], 1.0
    plant_step, plant_input = zoh(plant, np.vstack([aug.B[aug.plant], np.zeros((2, 1))]), PERIOD)
    _, _, C_z = closed_loop(
        aug, design.K, design.L, np.eye(3 * n), np.eye(aug.n_states), np.eye(n), noise_matrix(aug.n_outputs, NOISE)
    )
    pid = ObserverPid(design, PERIOD, anti_windup=False)
    state = np.array([0.0, 0.0, 0.0, 0.0, fault_rate])
    outputs = []
    for k in range(steps):
        measured = state[:3].copy()
        if noise_row is not None:
            measured[noise_row] += NOISE * np.sin(theta * k)
        u = pid.update(measured[1:2], measured[2:3], measured[0:1], np.zeros(1))
        pid.commit(u, u, measured[1:2], np.zeros(1, dtype=bool))
        true_state = np.zeros(aug.n_states)
        true_state[:3] = state[:3]
        if aug.actuator_faults:
            true_state[aug.f1] = state[3] - aug.h * np.arange(aug.p1) * state[4]
        outputs.append(C_z @ np.concatenate((state[:3], true_state - pid.estimate)))
        disturbance = np.sin(theta * k) if held_disturbance else 0.0
        state = plant_step @ state + plant_input @ (u + disturbance)
    return np.array(outputs), theta, C_z


def _steady_response(transition, inputs, C_z, column, theta, steps, advance):
    """z_k of s_{k+1} = transition s_k + inputs w_k for w_k = sin(theta (k + advance)) on ``column``, steady state."""
    response = (
        C_z
        @ np.linalg.solve(np.exp(1j * theta) * np.eye(transition.shape[0]) - transition, inputs[:, column])
        * np.exp(1j * theta * advance)
    )
    k = np.arange(steps)
    return np.imag(response[None, :] * np.exp(1j * theta * k)[:, None])


@pytest.mark.parametrize("row", [0, 1, 2])
def test_the_certified_loop_is_the_loop_that_runs_noise_channels(lqr_gains, row):
    """Each noise column of the sampled loop against the runtime observer fed sin noise on that row."""
    aug = agent_error_system(1, sensor_fault_rows=(1,))
    design = lqr_gains(aug)
    steps = 3000
    outputs, theta, C_z = _run_with_the_runtime_observer(aug, design, steps, noise_row=row)
    transition, inputs = sampled_loop(
        aug.A, aug.B, aug.C, design.K, design.L, PERIOD, aug.E, noise_matrix(aug.n_outputs, NOISE)
    )
    kept = np.setdiff1d(np.arange(transition.shape[0]), np.arange(aug.f1.start, aug.n_states))
    assert np.max(np.abs(np.linalg.eigvals(transition[np.ix_(kept, kept)]))) ** steps < 1e-9
    # eta_{k+1} is the loop's input w_k: the sample noise one period ahead
    expected = _steady_response(
        transition[np.ix_(kept, kept)], inputs[kept], C_z, aug.n_disturbances + row, theta, steps, advance=1
    )
    tail = slice(steps - 200, steps)
    np.testing.assert_allclose(outputs[tail], expected[tail], atol=1e-9 * np.max(np.abs(expected)), rtol=0)


def test_the_certified_loop_is_the_loop_that_runs_disturbance_channel(lqr_gains):
    """The baseline's v = d3, held over each period, against the runtime observer."""
    aug = agent_error_system(1, actuator_faults=False, sensor_fault_rows=())
    design = lqr_gains(aug)
    steps = 3000
    outputs, theta, C_z = _run_with_the_runtime_observer(aug, design, steps, held_disturbance=True)
    transition, inputs = sampled_loop(
        aug.A, aug.B, aug.C, design.K, design.L, PERIOD, aug.E, noise_matrix(aug.n_outputs, NOISE)
    )
    assert np.max(np.abs(np.linalg.eigvals(transition))) ** steps < 1e-7
    expected = _steady_response(transition, inputs, C_z, 0, theta, steps, advance=0)
    tail = slice(steps - 200, steps)
    np.testing.assert_allclose(outputs[tail], expected[tail], atol=1e-8 * np.max(np.abs(expected)), rtol=0)


def test_a_constant_fault_drops_out_at_every_sample_and_a_ramp_leaves_an_offset_of_order_T(lqr_gains):
    """Why the fault states are left out of the sampled norm, and what that leaves out (fault_rate_offsets)."""
    aug = agent_error_system(1, sensor_fault_rows=(1,))
    design = lqr_gains(aug)
    fault = np.arange(aug.f1.start, aug.n_states)
    transition, _ = sampled_loop(
        aug.A, aug.B, aug.C, design.K, design.L, PERIOD, np.zeros((aug.n_states, 0)), np.zeros((aug.n_outputs, 0))
    )
    rest = np.setdiff1d(np.arange(transition.shape[0]), fault)
    for rows in (aug.f1, aug.f2):
        constant = np.zeros(fault.size)
        constant[rows.start - fault[0] : rows.stop - fault[0]] = 1.0
        assert np.max(np.abs(transition[np.ix_(rest, fault)] @ constant)) < 1e-12

    outputs, _, C_z = _run_with_the_runtime_observer(aug, design, 3000, fault_rate=1.0)
    offsets = fault_rate_offsets(aug, design.K, design.L, PERIOD, C_z)
    assert np.linalg.norm(outputs[-1]) == pytest.approx(offsets[0], rel=1e-6)  # the actuator ramp, from the runtime
    halved = fault_rate_offsets(aug, design.K, design.L, PERIOD / 2, C_z)
    assert 0.4 < halved[0] / offsets[0] < 0.6  # first order in T: the held cancellation lags the ramp
    assert np.all(halved[1:] < offsets[1:])


@pytest.fixture(scope="module")
def shipped(private_gain_cache):
    """The certificates of the two shipped specs at their control period (synthesised in a private cache)."""
    out = {}
    for name in ("uav_helix", "biped_joints"):
        spec = load_spec(SPECS / f"{name}.yaml")
        design = design_gains(spec.design)
        out[name] = (design, certify_design(spec.design, design, spec.period))
    return out


@pytest.mark.parametrize("name", ["uav_helix", "biped_joints"])
def test_shipped_designs_sampled_loop_is_schur_stable_with_a_finite_norm(shipped, name):
    design, certificate = shipped[name]
    assert certificate.spectral_radius < 1.0
    assert np.isfinite(certificate.sampled.total) and certificate.sampled.total > 0
    # the recomputed continuous norm is the synthesis' verified one
    assert certificate.continuous.total == pytest.approx(design.hinf_norm, rel=10 * HINF_RTOL)
    assert certificate.continuous.total <= certificate.rho * (1 + HINF_RTOL)
    # sampling leaves the gain from the fault derivatives alone (to 1e-5); the noise channel carries the gap
    assert certificate.sampled.disturbance == pytest.approx(certificate.continuous.disturbance, rel=1e-4)


def test_uav_sampled_norm_is_within_one_percent_of_rho(shipped):
    """Measured: 0.010713 against rho 0.010690 (+0.21 %, so not <= rho) and the continuous 0.010589 (+1.2 %)."""
    _, certificate = shipped["uav_helix"]
    assert certificate.sampled.total == pytest.approx(certificate.rho, rel=0.01)
    assert abs(certificate.gap) < 0.02


def test_biped_sampled_norm_is_within_twice_rho(shipped):
    """Measured: 0.247 against rho 0.137 and the continuous 0.052: the 100 Hz biped loop does not meet rho.

    The excess is the noise on the integral row of the knee whose encoder carries the fault model (its position
    is known from int e and e' only); it shrinks with the period (docs/control.md, "Sampled-data certification").
    """
    _, certificate = shipped["biped_joints"]
    assert certificate.rho < certificate.sampled.total < 2.0 * certificate.rho
    assert not certificate.within_rho


@pytest.mark.parametrize("name", ["uav_helix", "biped_joints"])
def test_channel_norms_bound_the_total_both_ways(shipped, name):
    """max(||G_v||, ||G_eta||) <= ||[G_v, G_eta]|| <= sqrt(||G_v||^2 + ||G_eta||^2), continuous and sampled."""
    _, certificate = shipped[name]
    slack = 1 + HINF_RTOL  # each figure is an upper bound within HINF_RTOL / 10 of its norm
    for norms in (certificate.continuous, certificate.sampled):
        assert max(norms.disturbance, norms.noise) <= norms.total * slack
        assert norms.total <= np.hypot(norms.disturbance, norms.noise) * slack
