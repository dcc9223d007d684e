"""Observer (17)/(28) and control law (18) at the control period, with the PID integral state.

The continuous observer of eq. (28), in the standard sign (the paper's
"+ L C" in (19) is a typo, see docs/control.md),

    xhat' = A_bar xhat + B_bar u_fb + L (y - C_bar xhat),   u_fb = K xhat   (eq. (18)),

is discretized exactly under a zero-order hold: with u_fb and y constant
over one period T,

    xhat_k = Phi xhat_{k-1} + Gamma_u u_{k-1} + Gamma_y y_k,
    [Phi, Gamma_u, Gamma_y] from expm([[A_bar - L C_bar, B_bar, L], [0, 0, 0]] T).

Phi = exp((A_bar - L C_bar) T) is stable for every T when A_bar - L C_bar is
Hurwitz (forward Euler is not). The output is held from the newest sample
y_k rather than y_{k-1}: this removes a full period of measurement delay
from the loop at the same O(T) hold error. Whether the sampled loop is still
stable at the chosen T is checked by :func:`sampled_loop_spectral_radius`.

The PID integral state int e feeds the observer as the integral row of
y = C [int e; e; e'] (eq. (9)). :class:`ErrorIntegrator` integrates the
measured error (trapezoidal rule), or, where a sensor measures int x as
eq. (9) assumes, accumulates that sensor's increments less those of int r
(eq. (26): y - C r). Anti-windup is
conditional integration: while a DOF's input is saturated in the direction
its integral term pushes, its integral is frozen and the observer's integral
estimate is held at the frozen value, so the K_I term stops growing.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm


@dataclass(frozen=True)
class DiscreteObserver:
    """Exact ZOH discretization of eq. (28); ``step`` is one control period."""

    transition: np.ndarray   # Phi, N x N
    input_gain: np.ndarray   # [Gamma_u, Gamma_y], N x (m + l)
    n_inputs: int
    period: float

    @classmethod
    def from_continuous(cls, A, B, C, L, period: float) -> "DiscreteObserver":
        if period <= 0:
            raise ValueError(f"control period must be positive, got {period}")
        n, m, l = A.shape[0], B.shape[1], C.shape[0]
        generator = np.zeros((n + m + l, n + m + l))
        generator[:n, :n] = A - L @ C
        generator[:n, n:n + m] = B
        generator[:n, n + m:] = L
        step = expm(generator * period)
        return cls(step[:n, :n].copy(), step[:n, n:].copy(), m, float(period))

    def step(self, estimate: np.ndarray, feedback: np.ndarray, measurement: np.ndarray) -> np.ndarray:
        """xhat_k from xhat_{k-1}, the u_fb applied over the period, and y_k."""
        return self.transition @ estimate + self.input_gain @ np.concatenate((feedback, measurement))


def zoh(A: np.ndarray, B: np.ndarray, period: float) -> tuple:
    """Exact ZOH discretization (Phi, Gamma) of x' = A x + B u."""
    n, m = B.shape
    generator = np.zeros((n + m, n + m))
    generator[:n, :n], generator[:n, n:] = A, B
    step = expm(generator * period)
    return step[:n, :n], step[:n, n:]


def sampled_loop_spectral_radius(A, B, C, K, L, period: float, exogenous: slice | None = None) -> float:
    """Spectral radius of the sampled loop: ZOH plant (16), the observer above, u = K xhat.

    In coordinates (x_bar, xhat_e = x_bar - xhat) the fault-model states
    ``exogenous`` of x_bar evolve on their own (no input reaches them, eq.
    (16)): they are the signals being estimated, not part of the loop, and are
    left out. The remaining eigenvalues must lie inside the unit circle.
    """
    n = A.shape[0]
    plant_step, plant_input = zoh(A, B, period)
    observer = DiscreteObserver.from_continuous(A, B, C, L, period)
    gamma_u, gamma_y = observer.input_gain[:, :B.shape[1]], observer.input_gain[:, B.shape[1]:]
    # x_k = Pp x + Gp K xhat ; xhat_k = Phi xhat + Gu K xhat + Gy C (Pp x + Gp K xhat)
    loop = np.block([
        [plant_step, plant_input @ K],
        [gamma_y @ C @ plant_step, observer.transition + (gamma_u + gamma_y @ C @ plant_input) @ K],
    ])
    to_error = np.block([[np.eye(n), np.zeros((n, n))], [np.eye(n), -np.eye(n)]])  # its own inverse
    loop = to_error @ loop @ to_error
    keep = np.ones(2 * n, dtype=bool)
    if exogenous is not None:
        keep[exogenous] = False
    return float(np.max(np.abs(np.linalg.eigvals(loop[np.ix_(keep, keep)]))))


class ErrorIntegrator:
    """PID integral state int e, integrated from the measured error with the trapezoidal rule.

    ``update`` adds one period; DOFs flagged in ``frozen`` keep their value
    (conditional-integration anti-windup).
    """

    def __init__(self, n_dof: int, period: float):
        self.period = float(period)
        self.value = np.zeros(n_dof)
        self.frozen = np.zeros(n_dof, dtype=bool)
        self._last_error = None

    def reset(self, error=None) -> None:
        self.value[:] = 0.0
        self.frozen[:] = False
        self._last_error = None if error is None else np.array(error, dtype=float)

    def update(self, error: np.ndarray, increment: np.ndarray | None = None) -> np.ndarray:
        """Add one period: the trapezoid of the error, or ``increment`` when a sensor measured it."""
        if self._last_error is not None:
            if increment is None:
                increment = 0.5 * self.period * (self._last_error + error)
            self.value += np.where(self.frozen, 0.0, increment)
        self._last_error = np.array(error, dtype=float)
        return self.value


def windup_mask(commanded: np.ndarray, realized: np.ndarray, integral_push: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """DOFs whose integral should stop: the input is clipped and integrating further would push it deeper.

    ``commanded`` and ``realized`` are the feedback u_fb asked for and the one
    the saturated actuators deliver; ``integral_push`` is the rate at which
    the integral term moves u_fb (K_I,ii e_i).
    """
    shortfall = commanded - realized
    return (np.abs(shortfall) > tol) & (shortfall * integral_push > 0.0)
