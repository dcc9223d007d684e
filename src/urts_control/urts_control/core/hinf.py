"""Independent H-infinity norm of a stable LTI system G(s) = C (sI - A)^-1 B.

Two methods that share no code with the LMI synthesis, so they can check it:

* ``hinf_norm_hamiltonian``: bisection on gamma with the Hamiltonian test
  (Boyd, Balakrishnan and Kabamba 1989). For D = 0, gamma > ||G||_inf iff
      H(gamma) = [[A, B B' / gamma], [-C' C / gamma, -A']]
  has no eigenvalue on the imaginary axis. A near-imaginary eigenvalue j w
  counts as "gamma is below the norm" only when sigma_max(G(j w)) >= gamma is
  confirmed by direct evaluation, so rounding cannot fake a lower bound.
* ``peak_gain_sweep``: sigma_max(G(j w)) on a dense logarithmic grid around the
  system's poles, refined near the peak. It is a lower bound on the norm.

``hinf_norm`` runs both and checks they agree. It first splits the system into
the decoupled parts its matrices show (``decoupled_parts``: connected components
of the graph of non-zero entries of A, B and C, found from the matrices, not
from how they were built). After a permutation G(s) is then block diagonal, and
sigma_max of a block-diagonal matrix is the largest block's, so the norm is the
largest part's: an identity, not an approximation. Parts with identical matrices
are computed once. The bisection, the split and the cross-check are shared with
the discrete-time norm of sampled_data.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import hessenberg
from scipy.optimize import minimize_scalar
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


class UnstableSystemError(ValueError):
    """The H-infinity norm is infinite: A has an eigenvalue in the closed right half-plane."""


@dataclass(frozen=True)
class HinfNorm:
    value: float  # bisection upper bound within rtol of the norm (Hamiltonian; sampled_data: symplectic pencil)
    sweep_peak: float  # dense-sweep lower bound
    peak_frequency: float  # rad/s where the sweep peaks


def transfer_gain(A, B, C, points) -> np.ndarray:
    """sigma_max(C (s I - A)^-1 B) at each complex point s, through one Hessenberg reduction of A."""
    hess, unitary = hessenberg(A, calc_q=True)
    b_h = unitary.conj().T @ B
    c_h = C @ unitary
    size = A.shape[0]
    points = np.asarray(points, dtype=complex)
    gains = np.empty(len(points))
    chunk = max(1, int(2e6 // max(1, size * size)))
    for start in range(0, len(points), chunk):
        s = points[start : start + chunk]
        pencils = s[:, None, None] * np.eye(size) - hess[None]
        responses = c_h[None] @ np.linalg.solve(pencils, np.broadcast_to(b_h, (len(s),) + b_h.shape))
        gains[start : start + len(s)] = np.linalg.norm(responses, ord=2, axis=(1, 2))
    return gains


def frequency_response_gain(A, B, C, omegas) -> np.ndarray:
    """sigma_max(C (j w I - A)^-1 B) for each w."""
    return transfer_gain(A, B, C, 1j * np.asarray(omegas, dtype=float))


def _require_stable(A) -> np.ndarray:
    poles = np.linalg.eigvals(A)
    if poles.size and np.max(poles.real) >= 0:
        worst = poles[np.argmax(poles.real)]
        raise UnstableSystemError(f"A is not Hurwitz (eigenvalue {worst:.4g}): the H-infinity norm is infinite")
    return poles


def peak_gain_sweep(A, B, C, n_points: int = 2000) -> tuple[float, float]:
    """Dense-sweep lower bound (peak gain, its frequency) of ||C (sI - A)^-1 B||_inf."""
    poles = _require_stable(A)
    magnitudes = np.abs(poles[np.abs(poles) > 0])
    low = 1e-3 * (magnitudes.min() if magnitudes.size else 1.0)
    high = 1e3 * (magnitudes.max() if magnitudes.size else 1.0)
    omegas = np.concatenate([[0.0], np.logspace(np.log10(low), np.log10(high), n_points)])
    return refined_peak(lambda w: frequency_response_gain(A, B, C, w), omegas, lambda w: 1e-9 * w)


def refined_peak(gain, grid: np.ndarray, xatol) -> tuple[float, float]:
    """(peak, where) of ``gain`` over the increasing ``grid``, the grid's best point refined between its neighbours.

    ``gain(points)`` is an array of gains at ``points``; ``xatol(x)`` the refinement's tolerance at the grid's best
    point ``x``. A peak at either end of the grid, or a refinement that finds no more, stays the grid's.
    """
    gains = gain(grid)
    best = int(np.argmax(gains))
    if 0 < best < len(grid) - 1:
        refined = minimize_scalar(
            lambda x: -gain([x])[0],
            bounds=(grid[best - 1], grid[best + 1]),
            method="bounded",
            options={"xatol": xatol(grid[best])},
        )
        if -refined.fun > gains[best]:
            return float(-refined.fun), float(refined.x)
    return float(gains[best]), float(grid[best])


def _below_norm(A, B, C, gamma: float, imag_tol: float) -> bool:
    """True when gamma < ||G||_inf is certified by direct evaluation of the gain.

    Eigenvalues of H(gamma) within imag_tol (relative to ||H||) of the imaginary
    axis are candidates; sigma_max(G(j w)) is evaluated at their frequencies and
    at the midpoints between consecutive ones (between two crossings the gain
    exceeds gamma on a whole interval), and gamma is below the norm only if some
    value reaches gamma. A loose imag_tol thus costs evaluations, never a wrong
    lower bound.
    """
    hamiltonian = np.block([[A, B @ B.T / gamma], [-C.T @ C / gamma, -A.T]])
    eigenvalues = np.linalg.eigvals(hamiltonian)
    scale = max(1.0, np.linalg.norm(hamiltonian, 1))
    candidates = eigenvalues[np.abs(eigenvalues.real) < imag_tol * scale]
    omegas = np.unique(np.abs(candidates.imag))
    if omegas.size == 0:
        return False
    probes = np.concatenate([omegas, 0.5 * (omegas[1:] + omegas[:-1])])
    return bool(np.max(frequency_response_gain(A, B, C, probes)) >= gamma * (1 - 1e-12))


def bisect_norm(below_norm, lower: float, rtol: float) -> float:
    """Upper bound within relative rtol of a norm, from a lower bound > 0 and a certified test.

    ``below_norm(gamma)`` must be True only when gamma < norm is certified (a
    confirmed gain >= gamma) and False when gamma > norm. The bracket is grown
    by doubling, then halved.
    """
    upper = 2.0 * lower
    while below_norm(upper):
        lower, upper = upper, 2.0 * upper
    while upper - lower > rtol * lower:
        middle = 0.5 * (lower + upper)
        if below_norm(middle):
            lower = middle
        else:
            upper = middle
    return float(upper)


def hinf_norm_hamiltonian(A, B, C, lower: float = 0.0, rtol: float = 1e-6, imag_tol: float = 1e-5) -> float:
    """Upper bound within relative rtol of ||C (sI - A)^-1 B||_inf by Hamiltonian bisection."""
    A, B, C = (np.asarray(m, dtype=float) for m in (A, B, C))
    poles = _require_stable(A)
    if B.size == 0 or C.size == 0:
        return 0.0
    seed_omegas = np.concatenate([[0.0], np.unique(np.abs(poles))])
    lower = max(lower, float(np.max(frequency_response_gain(A, B, C, seed_omegas))))
    if lower == 0.0:
        return 0.0
    return bisect_norm(lambda gamma: _below_norm(A, B, C, gamma, imag_tol), lower, rtol)


def decoupled_parts(A, B, C) -> list:
    """(states, inputs, outputs) index arrays of the parts of x' = A x + B v, z = C x that share nothing.

    Nodes are the states, inputs and outputs; an edge joins states i and j when
    A[i, j] or A[j, i] is non-zero, state i and input k when B[i, k] is, output k
    and state i when C[k, i] is. Any non-zero entry couples, however small, so a
    part is never split where the matrices couple it. Parts without an input or
    an output are dropped (their transfer function is zero).
    """
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    rows, cols = [], []
    for matrix, row_offset, col_offset in ((A, 0, 0), (B, 0, n), (C, n + m, 0)):
        r, c = np.nonzero(matrix)
        rows.append(r + row_offset)
        cols.append(c + col_offset)
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    size = n + m + p
    graph = coo_matrix((np.ones(rows.size), (rows, cols)), shape=(size, size))
    _, labels = connected_components(graph, directed=False)
    parts = []
    for label in np.unique(labels):
        nodes = np.flatnonzero(labels == label)
        states, inputs, outputs = (
            nodes[nodes < n],
            nodes[(nodes >= n) & (nodes < n + m)] - n,
            nodes[nodes >= n + m] - n - m,
        )
        if states.size and inputs.size and outputs.size:
            parts.append((states, inputs, outputs))
    return parts


def norm_by_parts(A, B, C, part_norm) -> HinfNorm:
    """The largest of ``part_norm(a, b, c)`` over the decoupled parts; parts with identical matrices once."""
    best, computed = HinfNorm(value=0.0, sweep_peak=0.0, peak_frequency=0.0), {}
    for states, inputs, outputs in decoupled_parts(A, B, C):
        a, b, c = A[np.ix_(states, states)], B[np.ix_(states, inputs)], C[np.ix_(outputs, states)]
        key = (a.shape, b.shape, c.shape, a.tobytes(), b.tobytes(), c.tobytes())
        if key not in computed:
            computed[key] = part_norm(a, b, c)
        if computed[key].value > best.value:
            best = computed[key]
    return best


def cross_checked(value: float, sweep: float, frequency: float, rtol: float) -> HinfNorm:
    """The bisection bound ``value`` with its sweep lower bound; RuntimeError when the sweep exceeds it."""
    if sweep > value * (1 + 10 * rtol):
        raise RuntimeError(f"H-infinity cross-check failed: sweep peak {sweep:.9g} > bisection bound {value:.9g}")
    return HinfNorm(value=value, sweep_peak=sweep, peak_frequency=frequency)


def hinf_norm(A, B, C, rtol: float = 1e-6, sweep_points: int = 2000) -> HinfNorm:
    """H-infinity norm by Hamiltonian bisection, cross-checked by a dense frequency sweep, part by part.

    Stability is checked on the whole A. Raises RuntimeError if a part's sweep
    lower bound exceeds its bisection upper bound (beyond rtol), which would
    mean one of the two is wrong.
    """
    A, B, C = (np.asarray(m, dtype=float) for m in (A, B, C))
    _require_stable(A)

    def part_norm(a, b, c):
        peak, omega = peak_gain_sweep(a, b, c, sweep_points)
        return cross_checked(hinf_norm_hamiltonian(a, b, c, rtol=rtol), peak, omega, rtol)

    return norm_by_parts(A, B, C, part_norm)
