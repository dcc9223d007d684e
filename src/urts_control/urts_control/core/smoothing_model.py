"""Finite-difference smoothing model of a fault signal, paper eqs. (12)-(15).

A smooth fault f(t) in R^{n_f} is represented by the window of its delayed
samples F(t) = [f(t); f(t-h); ...; f(t-(p-1)h)] (eq. (14)). Each sample's
derivative is approximated from the window with backward-grid finite
differences (eq. (13)):

    d/dt f(t-jh) = (1/h) sum_k a_jk f(t-kh) + eps_j(t),   eps_j in O(h^(p-1)),

so that F' = A_f F + v with A_f = (a_jk / h) (x) I_{n_f} and f = C_f F,
C_f = [1 0 ... 0] (x) I_{n_f} (eq. (15)). The paper writes A_i = (a_jk) (x) I
and keeps 1/h in (13); here the 1/h is folded into A_f so that (14) holds in
physical time units.

The coefficients are computed, not tabulated: row j of (a_jk) is the unique
solution of the Taylor moment conditions

    sum_k a_jk (j - k)^m = delta_{m,1},   m = 0, ..., p-1,

which makes the formula exact for every polynomial of degree < p. They are
solved in exact rational arithmetic, so any window p is free of the
Vandermonde system's rounding.

Because the model reproduces polynomials of degree < p exactly, (a_jk) is the
differentiation matrix of that polynomial space and is nilpotent: every
eigenvalue of A_f is 0 (constant, ramp, ... faults are equilibria of the
model). The synthesis must take this into account (see docs/control.md).

Two exact facts used downstream:

* Similarity to the Taylor model. With T[k, m] = (-k h)^m / m!, the window of
  a polynomial of degree < p is F = T psi, psi = [f, f', ..., f^(p-1)](t), and
  (1/h)(a_jk) = T S T^-1 with S the upper shift (psi' = S psi): the window
  model is the (p-1)-th order polynomial fault model in other coordinates.
  The synthesis solves its LMIs in the well-scaled psi coordinates.
* The residual. For a fault of degree p the residual of (13) is exactly
  v = r f^(p) with r_j = -(h^(p-1)/p!) sum_k a_jk (j-k)^p; for any smooth fault
  it is r f^(p)(t) + O(h^p). So the eps_j of (14) all move with one scalar
  per channel, the p-th derivative of the fault, which is the disturbance the
  design attenuates.
"""

from __future__ import annotations

from fractions import Fraction
from math import factorial

import numpy as np


def finite_difference_coefficients(p: int) -> np.ndarray:
    """Return the p x p matrix (a_jk) of eq. (13) for the grid t - k h, k = 0..p-1.

    Row j holds the weights of d/dt f(t - j h) ~ (1/h) sum_k a_jk f(t - k h).
    """
    return np.array([[float(a) for a in row] for row in _exact_coefficients(p)])


def _exact_coefficients(p: int) -> list:
    """(a_jk) as Fractions: row j solves sum_k a_jk (j - k)^m = delta_{m,1}, m < p."""
    if int(p) != p or p < 2:
        raise ValueError(f"window p must be an integer >= 2 (eq. (12) needs |Z0| > 1), got {p!r}")
    p = int(p)
    rhs = [Fraction(1 if m == 1 else 0) for m in range(p)]
    return [_solve_exact([[Fraction(j - k) ** m for k in range(p)] for m in range(p)], rhs) for j in range(p)]


def residual_direction(p: int, h: float) -> np.ndarray:
    """r of v = r f^(p): the residual of eq. (13), per unit p-th derivative of the fault (length p)."""
    coefficients = finite_difference_coefficients(p)
    offsets = np.arange(p)
    moments = np.array([[(j - k) ** p for k in offsets] for j in offsets], dtype=float)
    return -(h ** (p - 1)) / factorial(p) * np.sum(coefficients * moments, axis=1)


def taylor_transform(p: int, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(T, T^-1) with F = T psi, psi = [f, f', ..., f^(p-1)]; T^-1 from the exact rational inverse."""
    vandermonde = [[Fraction(-k) ** m for m in range(p)] for k in range(p)]
    inverse_columns = [_solve_exact(vandermonde, [Fraction(int(r == c)) for r in range(p)]) for c in range(p)]
    inverse_vandermonde = np.array([[float(inverse_columns[c][r]) for c in range(p)] for r in range(p)])
    scale = np.array([h**m / factorial(m) for m in range(p)])
    transform = np.array([[float(v) for v in row] for row in vandermonde]) * scale[None, :]
    return transform, inverse_vandermonde / scale[:, None]


def taylor_fault_model(n_f: int, p: int, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The window model (14)-(15) in derivative coordinates psi (F = T psi), built exactly.

    Returns (S (x) I, [1 0 ... 0] (x) I, (T^-1 r) (x) I, T (x) I): the shift
    dynamics, the output selector, the residual direction and the transform.
    T^-1 r is evaluated in rational arithmetic, so these are accurate for any p
    although T itself is ill-conditioned (its columns scale as h^m).
    """
    identity = np.eye(n_f)
    shift = np.diag(np.ones(p - 1), 1)
    selector = np.zeros((1, p))
    selector[0, 0] = 1.0
    coefficients = _exact_coefficients(p)
    moments = [sum(coefficients[j][k] * Fraction(j - k) ** p for k in range(p)) for j in range(p)]
    vandermonde = [[Fraction(-k) ** m for m in range(p)] for k in range(p)]
    direction = _solve_exact(vandermonde, moments)  # V^-1 (sum_k a_jk (j-k)^p)_j
    residual = np.array([-float(direction[m]) * factorial(m) / factorial(p) * h ** (p - 1 - m) for m in range(p)])
    transform, _ = taylor_transform(p, h)
    return (
        np.kron(shift, identity),
        np.kron(selector, identity),
        np.kron(residual[:, None], identity),
        np.kron(transform, identity),
    )


def _solve_exact(matrix: list, rhs: list) -> list:
    """Gauss-Jordan elimination over the rationals (the matrix is a nonsingular Vandermonde)."""
    size = len(rhs)
    rows = [list(matrix[i]) + [rhs[i]] for i in range(size)]
    for col in range(size):
        pivot = next(r for r in range(col, size) if rows[r][col] != 0)
        rows[col], rows[pivot] = rows[pivot], rows[col]
        pivot_value = rows[col][col]
        rows[col] = [value / pivot_value for value in rows[col]]
        for r in range(size):
            if r != col and rows[r][col] != 0:
                factor = rows[r][col]
                rows[r] = [a - factor * b for a, b in zip(rows[r], rows[col])]
    return [rows[i][size] for i in range(size)]


def fault_model(n_f: int, p: int, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Return (A_f, C_f) of eqs. (14)-(15) for an n_f-channel fault, window p, grid h.

    A_f = (a_jk / h) (x) I_{n_f} is (p n_f) x (p n_f); C_f = [1 0 ... 0] (x) I_{n_f}
    picks f(t) out of F(t).
    """
    if h <= 0:
        raise ValueError(f"grid h must be positive, got {h!r}")
    if n_f < 0:
        raise ValueError(f"number of fault channels must be >= 0, got {n_f!r}")
    identity = np.eye(n_f)
    a_f = np.kron(finite_difference_coefficients(p) / h, identity)
    selector = np.zeros((1, p))
    selector[0, 0] = 1.0
    c_f = np.kron(selector, identity)
    return a_f, c_f


def fault_disturbance(n_f: int, p: int, h: float) -> np.ndarray:
    """E_f = r (x) I_{n_f}: how the faults' p-th derivatives enter F' = A_f F + E_f f^(p)."""
    return np.kron(residual_direction(p, h)[:, None], np.eye(n_f))


def sample_window(f, t: float, p: int, h: float) -> np.ndarray:
    """Stack F(t) = [f(t); f(t-h); ...; f(t-(p-1)h)] of eq. (14) for a callable f(t) -> array."""
    return np.concatenate([np.atleast_1d(np.asarray(f(t - k * h), dtype=float)) for k in range(p)])
