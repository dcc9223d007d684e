"""Independent H-infinity norm: Hamiltonian bisection and dense sweep against closed forms and scipy."""
import numpy as np
import pytest

from urts_control.core.hinf import (
    UnstableSystemError, frequency_response_gain, hinf_norm, hinf_norm_hamiltonian, peak_gain_sweep,
)


def test_first_order_lag_norm_is_its_dc_gain():
    a = 2.5
    norm = hinf_norm(np.array([[-a]]), np.array([[1.0]]), np.array([[1.0]]), rtol=1e-8)
    assert norm.value == pytest.approx(1 / a, rel=1e-7)
    assert norm.sweep_peak == pytest.approx(1 / a, rel=1e-9)
    assert norm.peak_frequency == 0.0


@pytest.mark.parametrize("zeta", [0.02, 0.1, 0.5])
def test_resonant_peak_of_a_second_order_system(zeta):
    w0 = 7.0
    A = np.array([[0.0, 1.0], [-w0**2, -2 * zeta * w0]])
    B, C = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])
    exact = 1 / (2 * zeta * np.sqrt(1 - zeta**2) * w0**2)
    norm = hinf_norm(A, B, C, rtol=1e-8)
    assert norm.value == pytest.approx(exact, rel=1e-6)
    assert norm.sweep_peak <= norm.value * (1 + 1e-7)
    assert norm.peak_frequency == pytest.approx(w0 * np.sqrt(1 - 2 * zeta**2), rel=1e-4)


def test_block_diagonal_norm_is_the_largest_block():
    blocks = [(-1.0, 1.0), (-0.2, 0.5), (-3.0, 4.0)]  # (pole, gain): block norms 1, 2.5, 1.333
    A = np.diag([p for p, _ in blocks])
    B = np.diag([g for _, g in blocks])
    assert hinf_norm_hamiltonian(A, B, np.eye(3), rtol=1e-9) == pytest.approx(2.5, rel=1e-8)


def test_random_mimo_system_against_a_plain_dense_sweep():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((8, 8))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.3) * np.eye(8)
    B, C = rng.standard_normal((8, 3)), rng.standard_normal((2, 8))
    omegas = np.concatenate([[0.0], np.logspace(-3, 3, 20000)])
    # sigma_max of G(jw) by a direct solve per frequency (no Hessenberg reduction, no shared code)
    responses = C @ np.linalg.solve(1j * omegas[:, None, None] * np.eye(8) - A, np.broadcast_to(B, (len(omegas), 8, 3)))
    gains = np.linalg.svd(responses, compute_uv=False)[:, 0]
    value = hinf_norm_hamiltonian(A, B, C, rtol=1e-8)
    assert np.max(gains) <= value * (1 + 1e-7)
    assert value == pytest.approx(np.max(gains), rel=1e-3)  # the grid comes within 0.1 % of the peak
    np.testing.assert_allclose(frequency_response_gain(A, B, C, omegas[::500]), gains[::500], rtol=1e-9)


def test_unstable_system_has_no_finite_norm():
    with pytest.raises(UnstableSystemError, match="not Hurwitz"):
        peak_gain_sweep(np.array([[0.1]]), np.eye(1), np.eye(1))
    with pytest.raises(UnstableSystemError):
        hinf_norm_hamiltonian(np.array([[0.0, 1.0], [0.0, 0.0]]), np.eye(2), np.eye(2))
