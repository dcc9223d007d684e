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
stable at the chosen T is checked by :func:`sampled_loop_spectral_radius`, and its
H-infinity norm computed by core/sampled_data.py.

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

    transition: np.ndarray  # Phi, N x N
    input_gain: np.ndarray  # [Gamma_u, Gamma_y], N x (m + l)
    n_inputs: int
    period: float

    @classmethod
    def from_continuous(cls, A, B, C, L, period: float) -> DiscreteObserver:
        if period <= 0:
            raise ValueError(f"control period must be positive, got {period}")
        n, m, l = A.shape[0], B.shape[1], C.shape[0]
        generator = np.zeros((n + m + l, n + m + l))
        generator[:n, :n] = A - L @ C
        generator[:n, n : n + m] = B
        generator[:n, n + m :] = L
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


def sampled_loop(A, B, C, K, L, period: float, E, D) -> tuple[np.ndarray, np.ndarray]:
    """The loop as it runs at ``period``: ZOH plant (16), the observer above, u = K xhat (eq. (18)).

    Parameters
    ----------
    A, B, C : ndarray
        A_bar, B_bar, C_bar of eq. (16).
    K, L : ndarray
        Control gain (18) and observer gain (17).
    period : float
        Control period T (s).
    E : ndarray
        How v enters, x_bar' = A x_bar + B u + E v; v is held over each period.
    D : ndarray
        How the measurement noise enters, y_k = C x_bar_k + D eta_k.

    Returns
    -------
    transition, inputs : ndarray
        s_{k+1} = transition s_k + inputs [v_k; eta_{k+1}] in s_k = [x_bar_k; e_hat_k], e_hat_k = x_bar_k - xhat_k
        (the estimate after the update with y_k). eta is taken one period ahead because xhat_{k+1} uses the newest
        sample y_{k+1}; a one-period shift of an input channel changes no gain on the unit circle.
    """
    n, m = B.shape
    plant_step, plant_inputs = zoh(A, np.hstack((B, E)), period)
    plant_input, plant_disturbance = plant_inputs[:, :m], plant_inputs[:, m:]
    observer = DiscreteObserver.from_continuous(A, B, C, L, period)
    gamma_u, gamma_y = observer.input_gain[:, :m], observer.input_gain[:, m:]
    # x_{k+1} = Pp x + Gp K xhat + Gv v ; xhat_{k+1} = Phi xhat + Gu K xhat + Gy (C x_{k+1} + D eta_{k+1})
    transition = np.block(
        [
            [plant_step, plant_input @ K],
            [gamma_y @ C @ plant_step, observer.transition + (gamma_u + gamma_y @ C @ plant_input) @ K],
        ]
    )
    inputs = np.block(
        [
            [plant_disturbance, np.zeros((n, D.shape[1]))],
            [gamma_y @ C @ plant_disturbance, gamma_y @ D],
        ]
    )
    to_error = np.block([[np.eye(n), np.zeros((n, n))], [np.eye(n), -np.eye(n)]])  # its own inverse
    return to_error @ transition @ to_error, to_error @ inputs


def sampled_loop_spectral_radius(A, B, C, K, L, period: float, exogenous: slice | None = None) -> float:
    """Spectral radius of :func:`sampled_loop`, the fault-model states ``exogenous`` of x_bar left out.

    Those states evolve on their own (no input reaches them, eq. (16)): they
    are the signals being estimated, not part of the loop. The remaining
    eigenvalues must lie inside the unit circle.
    """
    n = A.shape[0]
    transition, _ = sampled_loop(A, B, C, K, L, period, np.zeros((n, 0)), np.zeros((C.shape[0], 0)))
    keep = np.ones(2 * n, dtype=bool)
    if exogenous is not None:
        keep[exogenous] = False
    return float(np.max(np.abs(np.linalg.eigvals(transition[np.ix_(keep, keep)]))))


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


def windup_mask(
    commanded: np.ndarray, realized: np.ndarray, integral_push: np.ndarray, tol: float = 1e-9
) -> np.ndarray:
    """DOFs whose integral should stop: the input is clipped and integrating further would push it deeper.

    ``commanded`` and ``realized`` are the feedback u_fb asked for and the one
    the saturated actuators deliver; ``integral_push`` is the rate at which
    the integral term moves u_fb (K_I,ii e_i).
    """
    shortfall = commanded - realized
    return (np.abs(shortfall) > tol) & (shortfall * integral_push > 0.0)
