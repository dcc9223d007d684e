"""Finite-difference smoothing model, eqs. (12)-(15): coefficients, exactness on polynomials, O(h^(p-1)) error."""

from math import factorial

import numpy as np
import pytest

from urts_control.core.smoothing_model import (
    fault_disturbance,
    fault_model,
    finite_difference_coefficients,
    residual_direction,
    sample_window,
    taylor_fault_model,
    taylor_transform,
)


def _lagrange_derivative_weights(p: int) -> np.ndarray:
    """Independent construction: d/dt of the interpolating polynomial through t - k h, k < p, at t - j h (h = 1).

    Differentiates the Lagrange basis with numpy's polynomial class; shares nothing with the module's
    rational Taylor-moment solve.
    """
    nodes = -np.arange(p, dtype=float)
    weights = np.empty((p, p))
    for k in range(p):
        basis = np.polynomial.Polynomial.fromroots(np.delete(nodes, k))
        basis = basis / basis(nodes[k])
        weights[:, k] = basis.deriv()(nodes)
    return weights


def test_two_point_window_is_the_backward_and_forward_difference():
    # d/dt f(t) ~ (f(t) - f(t-h))/h and the same slope at t - h
    np.testing.assert_array_equal(finite_difference_coefficients(2), [[1.0, -1.0], [1.0, -1.0]])


@pytest.mark.parametrize("p", [2, 3, 4, 5, 7, 9])
def test_coefficients_match_an_independent_lagrange_construction(p):
    np.testing.assert_allclose(finite_difference_coefficients(p), _lagrange_derivative_weights(p), atol=1e-9)


@pytest.mark.parametrize("p", [3, 6, 11])
def test_coefficients_satisfy_the_taylor_moment_conditions(p):
    a = finite_difference_coefficients(p)
    offsets = np.arange(p)
    for m in range(p):
        moments = np.array([[(j - k) ** m for k in offsets] for j in offsets], dtype=float)
        np.testing.assert_allclose(np.sum(a * moments, axis=1), float(m == 1), atol=1e-9 * 10.0 ** (p / 2))


def test_window_and_grid_are_validated():
    for p in (1, 2.5, 0):
        with pytest.raises(ValueError, match="window p"):
            finite_difference_coefficients(p)
    with pytest.raises(ValueError, match="grid h"):
        fault_model(1, 3, 0.0)


def test_fault_model_has_the_kronecker_structure_of_eq_15():
    n_f, p, h = 3, 4, 0.02
    A_f, C_f = fault_model(n_f, p, h)
    np.testing.assert_allclose(A_f, np.kron(finite_difference_coefficients(p) / h, np.eye(n_f)))
    np.testing.assert_array_equal(C_f, np.hstack([np.eye(n_f), np.zeros((n_f, (p - 1) * n_f))]))
    F = np.arange(p * n_f, dtype=float)
    np.testing.assert_array_equal(C_f @ F, F[:n_f])  # f(t) is the window's newest sample


@pytest.mark.parametrize("p", [2, 3, 4, 5, 6])
def test_model_is_exact_on_polynomials_of_degree_below_p(p):
    rng = np.random.default_rng(p)
    h, t = 0.05, 0.7
    coefficients = rng.standard_normal((2, p))  # two channels, degree p - 1
    f = lambda s: np.array([np.polyval(c, s) for c in coefficients])  # noqa: E731
    fd = lambda s: np.array([np.polyval(np.polyder(c), s) for c in coefficients])  # noqa: E731
    A_f, _ = fault_model(2, p, h)
    np.testing.assert_allclose(A_f @ sample_window(f, t, p, h), sample_window(fd, t, p, h), rtol=1e-8, atol=1e-8)
    # and the residual direction is exact for degree p: v = r f^(p)
    top = rng.standard_normal(p + 1)
    g = lambda s: np.array([np.polyval(top, s)])  # noqa: E731
    gd = lambda s: np.array([np.polyval(np.polyder(top), s)])  # noqa: E731
    residual = sample_window(gd, t, p, h) - fault_model(1, p, h)[0] @ sample_window(g, t, p, h)
    np.testing.assert_allclose(residual, residual_direction(p, h) * top[0] * factorial(p), rtol=1e-6, atol=1e-10)


@pytest.mark.parametrize("p", [2, 3, 4, 5])
def test_approximation_error_shrinks_as_h_to_the_p_minus_1(p):
    """Measured order of the residual of (13) on a smooth fault (sin(3t) + 0.5 cos t): slope of log error vs log h."""
    f = lambda s: np.array([np.sin(3 * s) + 0.5 * np.cos(s)])  # noqa: E731
    fd = lambda s: np.array([3 * np.cos(3 * s) - 0.5 * np.sin(s)])  # noqa: E731
    grids = 0.04 * 0.5 ** np.arange(5)
    errors = []
    for h in grids:
        A_f, _ = fault_model(1, p, h)
        errors.append(
            max(
                np.max(np.abs(A_f @ sample_window(f, t, p, h) - sample_window(fd, t, p, h)))
                for t in np.linspace(0.3, 2.0, 7)
            )
        )
    order = np.polyfit(np.log(grids), np.log(errors), 1)[0]
    print(f"p = {p}: errors {['%.3g' % e for e in errors]}, measured order {order:.3f} (theory {p - 1})")
    assert abs(order - (p - 1)) < 0.15


def test_model_is_nilpotent_so_constant_faults_are_equilibria():
    for p in (2, 3, 5):
        A_f, _ = fault_model(2, p, 0.01)
        scale = np.linalg.norm(A_f)
        assert np.linalg.norm(np.linalg.matrix_power(A_f, p)) < 1e-9 * scale**p
        np.testing.assert_allclose(A_f @ np.ones(2 * p), 0.0, atol=1e-9)  # a constant window does not move


@pytest.mark.parametrize("p", [2, 3, 4, 6])
def test_window_model_is_similar_to_the_taylor_shift_model(p):
    h = 0.01
    T, T_inv = taylor_transform(p, h)
    np.testing.assert_allclose(T @ T_inv, np.eye(p), atol=1e-9)
    shift = np.diag(np.ones(p - 1), 1)
    A_f, _ = fault_model(1, p, h)
    # A_f T = T S column by column, relative to each column's scale (T's columns scale as h^m)
    column_error = np.linalg.norm(A_f @ T - T @ shift, axis=0) / (np.linalg.norm(A_f) * np.linalg.norm(T, axis=0))
    assert np.max(column_error) < 1e-12
    S, C_psi, residual, transform = taylor_fault_model(1, p, h)
    np.testing.assert_array_equal(S, shift)
    np.testing.assert_allclose(transform @ residual, fault_disturbance(1, p, h), rtol=1e-8, atol=1e-14)
    np.testing.assert_array_equal(C_psi @ T_inv, fault_model(1, p, h)[1] @ T @ T_inv)
