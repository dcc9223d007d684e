"""Independent H-infinity norm: Hamiltonian bisection and dense sweep against closed forms and scipy."""

import numpy as np
import pytest

from urts_control.core.hinf import (
    UnstableSystemError,
    decoupled_parts,
    frequency_response_gain,
    hinf_norm,
    hinf_norm_hamiltonian,
    peak_gain_sweep,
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
    A = np.array([[0.0, 1.0], [-(w0**2), -2 * zeta * w0]])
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


def _random_stable(rng, size, inputs, outputs):
    A = rng.standard_normal((size, size))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(size)
    return A, rng.standard_normal((size, inputs)), rng.standard_normal((outputs, size))


def test_decoupled_parts_are_found_from_the_matrices_and_give_the_same_norm():
    rng = np.random.default_rng(7)
    blocks = [_random_stable(rng, 4, 2, 1), _random_stable(rng, 3, 1, 2), _random_stable(rng, 5, 1, 1)]
    A = np.zeros((12, 12))
    B = np.zeros((12, 4))
    C = np.zeros((4, 12))
    s = i = o = 0
    for a, b, c in blocks:
        (
            A[s : s + len(a), s : s + len(a)],
            B[s : s + len(a), i : i + b.shape[1]],
            C[o : o + c.shape[0], s : s + len(a)],
        ) = a, b, c
        s, i, o = s + len(a), i + b.shape[1], o + c.shape[0]
    order, inputs, outputs = rng.permutation(12), rng.permutation(4), rng.permutation(4)  # hide the structure
    A, B, C = A[np.ix_(order, order)], B[np.ix_(order, inputs)], C[np.ix_(outputs, order)]
    parts = decoupled_parts(A, B, C)
    assert sorted(len(states) for states, _, _ in parts) == [3, 4, 5]
    whole = hinf_norm_hamiltonian(A, B, C, rtol=1e-9)  # bisection on the whole system, no splitting
    assert hinf_norm(A, B, C, rtol=1e-9).value == pytest.approx(whole, rel=1e-7)
    assert whole == pytest.approx(max(hinf_norm_hamiltonian(*blk, rtol=1e-9) for blk in blocks), rel=1e-7)


def test_a_tiny_coupling_keeps_two_parts_together():
    A = np.diag([-1.0, -2.0])
    A[0, 1] = 1e-14
    assert len(decoupled_parts(A, np.eye(2), np.eye(2))) == 1
    assert len(decoupled_parts(np.diag([-1.0, -2.0]), np.eye(2), np.eye(2))) == 2
