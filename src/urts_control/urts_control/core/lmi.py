"""The LMIs of the H-infinity observer-based PID synthesis and the closed loop they certify (paper (17)-(20)).

Building only: the design models (eq. (16) in window or derivative coordinates), the stabilised closed loop
(19) with its performance output, the unsplit Riccati-like residual, and the two LMIs of the split (step 1 in
W1 = P1^-1, Y1 = K_e W1; step 2 in P2, Y2 = P2 L) as cvxpy problems with the readers of their solutions.
core/synthesis.py solves them, core/verification.py checks what comes out. Derivation: docs/control.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from scipy.linalg import sqrtm

from .augmented_system import AugmentedSystem
from .smoothing_model import taylor_fault_model

#: Strictness of both LMIs: each is required <= -MARGIN * I, far above the
#: solvers' 1e-8 feasibility tolerance.
MARGIN = 1e-4


@dataclass(frozen=True)
class DesignModel:
    """(A_bar, B_bar, C_bar, E) in some coordinates of x_bar, with the plant block first."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    E: np.ndarray
    plant: slice
    transform: np.ndarray  # x_bar = transform @ (these coordinates)

    @property
    def n_states(self) -> int:
        return self.A.shape[0]


def derivative_coordinates(aug: AugmentedSystem) -> DesignModel:
    """Eq. (16) with each fault window F replaced by psi = [f, f', ...] (F = T psi, smoothing_model).

    The plant block is untouched; the fault blocks become exact shift chains and
    the residual directions are computed in rational arithmetic, so the LMIs see
    well-scaled data instead of the 1/h^m spread of the window coordinates.
    """
    A, C, E = aug.A.copy(), aug.C.copy(), aug.E.copy()
    transform = np.eye(aug.n_states)
    blocks = []
    if aug.actuator_faults:
        blocks.append((aug.f1, aug.n_dof, aug.p1))
    if aug.n_sensor_faults:
        blocks.append((aug.f2, aug.n_sensor_faults, aug.p2))
    for rows, n_f, p in blocks:
        shift, _, residual, window_transform = taylor_fault_model(n_f, p, aug.h)
        A[rows, rows] = shift
        # The coupling B C1 and the sensor placement C2 read f = F[first block] = psi[first block]: unchanged.
        columns = np.flatnonzero(np.any(aug.E[rows] != 0, axis=0))
        E[rows] = 0.0
        E[rows, columns[0] : columns[-1] + 1] = residual
        transform[rows, rows] = window_transform
    return DesignModel(A=A, B=aug.B, C=C, E=E, plant=aug.plant, transform=transform)


def window_coordinates(aug: AugmentedSystem) -> DesignModel:
    return DesignModel(A=aug.A, B=aug.B, C=aug.C, E=aug.E, plant=aug.plant, transform=np.eye(aug.n_states))


def fault_cancelling_gain(aug: AugmentedSystem, K_plant: np.ndarray) -> np.ndarray:
    """Full K = [K_e, K_F1 = -C1, K_F2 = 0] from the PID block K_e (m x 3n).

    The same K in window and derivative coordinates, since C1 T = C1.
    """
    K = np.zeros((aug.n_inputs, aug.n_states))
    K[:, aug.plant] = K_plant
    if aug.actuator_faults:
        K[:, aug.f1] = -aug.C1
    return K


def noise_matrix(n_outputs: int, measurement_noise) -> np.ndarray:
    """D = diag(sigma): y = C_bar x_bar + D eta, eta the (unit-weighted) measurement noise channel."""
    sigma = np.broadcast_to(np.asarray(measurement_noise, dtype=float), (n_outputs,))
    if np.any(sigma <= 0):
        raise ValueError(
            "measurement_noise must be positive: without it the minimal rho is approached only as L -> inf"
        )
    return np.diag(sigma)


def closed_loop(model, K: np.ndarray, L: np.ndarray, Q1, Q2, R, D):
    """(A_t, G_t, C_z) of the stabilised loop x_t = [e; e_hat] driven by [v; eta], output z.

    This is closed loop (19) with the exogenous fault states removed (they do not
    reach e, e_hat or u_net once K_F1 = -C1 and K_F2 = 0):
        e'     = (A + B K_e) e - B K e_hat + E_e v
        e_hat' = (A_bar - L C_bar) e_hat + E v - L D eta
        z      = [Q1^1/2 e; Q2^1/2 e_hat; R^1/2 (K_e e - K e_hat)]
    ``model`` is an AugmentedSystem or a DesignModel (then Q2, K, L are in its coordinates).
    """
    p = model.plant
    A, B = model.A[p, p], model.B[p]
    K_e = K[:, p]
    n_e, N = A.shape[0], model.A.shape[0]
    A_t = np.block([[A + B @ K_e, -B @ K], [np.zeros((N, n_e)), model.A - L @ model.C]])
    n_eta = D.shape[1]
    G_t = np.block([[model.E[p], np.zeros((n_e, n_eta))], [model.E, -L @ D]])
    R_half = np.real(sqrtm(R))
    C_z = np.block(
        [
            [np.real(sqrtm(Q1)), np.zeros((n_e, N))],
            [np.zeros((N, n_e)), np.real(sqrtm(Q2))],
            [R_half @ K_e, -R_half @ K],
        ]
    )
    return A_t, G_t, C_z


def full_closed_loop(aug: AugmentedSystem, K: np.ndarray, L: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed loop (19) in x_tilde = [x_bar; e_hat] with u = K x_hat: (A_tilde, G_tilde) for v.

    G_tilde = [E; E]: v drives the plant block and the estimation-error block.
    """
    N = aug.n_states
    A_tilde = np.block([[aug.A + aug.B @ K, -aug.B @ K], [np.zeros((N, N)), aug.A - L @ aug.C]])
    return A_tilde, np.vstack([aug.E, aug.E])


def riccati_residual(model, K, L, P1, P2, rho, Q1, Q2, R, D) -> float:
    """Largest eigenvalue of Q + P A_t + A_t' P + K_t' R K_t + P G G' P / rho^2 (unsplit), P = diag(P1, P2)."""
    A_t, G_t, C_z = closed_loop(model, K, L, Q1, Q2, R, D)
    n_e = P1.shape[0]
    P = np.zeros_like(A_t)
    P[:n_e, :n_e], P[n_e:, n_e:] = P1, P2
    PG = P @ G_t
    M = C_z.T @ C_z + P @ A_t + A_t.T @ P + PG @ PG.T / rho**2
    return float(np.max(np.linalg.eigvalsh(0.5 * (M + M.T))))


# ------------------------------------------------------------------ the two LMIs


def _sym(expr):
    return 0.5 * (expr + expr.T)


def controller_lmi(A, B, G1, Q1, R, alpha, inv_rho2, margin):
    """Step 1: the LMI in W1 = P1^-1, Y1 = K_e W1 (minimise trace P1), and the reader of (K_e, P1) once solved.

    A W1 + B Y1 + (.)' + c G1 G1'/rho^2 + W1 (Q1 + alpha I) W1 + Y1' R Y1 <= -margin I,
    written as a Schur complement; Z >= W1^-1 bounds trace(P1).
    """
    n_e, m = B.shape
    W1 = cp.Variable((n_e, n_e), symmetric=True)
    Y1 = cp.Variable((m, n_e))
    Z = cp.Variable((n_e, n_e), symmetric=True)
    Q_half = np.real(sqrtm(Q1 + alpha * np.eye(n_e)))
    R_half = np.real(sqrtm(R))
    core = A @ W1 + B @ Y1 + (A @ W1 + B @ Y1).T + inv_rho2 * (G1 @ G1.T) + margin * np.eye(n_e)
    lmi = cp.bmat(
        [
            [core, W1 @ Q_half, Y1.T @ R_half],
            [Q_half @ W1, -np.eye(n_e), np.zeros((n_e, m))],
            [R_half @ Y1, np.zeros((m, n_e)), -np.eye(m)],
        ]
    )
    trace_bound = cp.bmat([[Z, np.eye(n_e)], [np.eye(n_e), W1]])
    problem = cp.Problem(cp.Minimize(cp.trace(Z)), [_sym(lmi) << 0, W1 >> margin * np.eye(n_e), _sym(trace_bound) >> 0])

    def solution():
        W1_value = 0.5 * (W1.value + W1.value.T)
        return Y1.value @ np.linalg.inv(W1_value), np.linalg.inv(W1_value)

    return problem, solution


def observer_lmi(model, K, coupling, Q2, R, D, alpha, young_factor, rho2_bound, pole_radius, decay_rate, margin):
    """Step 2: the LMI in P2, Y2 = P2 L with K fixed, and the reader of (L, P2, rho^2) once solved.

    P2 A_bar - Y2 C_bar + (.)' + Q2 + K'RK + S'S/alpha
        + c [P2 E, -Y2 D][P2 E, -Y2 D]' / rho^2 <= -margin I,
    with S = -(P1 B K + K_e' R K) the off-diagonal block, and the disk
    [[-r P2, P2 A_bar - Y2 C_bar], [*, -r P2]] <= 0 placing every observer pole
    within radius r (quadratic D-stability with the same P2), and, when
    ``decay_rate`` beta > 0, P2 (A_bar - L C_bar) + (.)' + 2 beta P2 <= 0, which
    puts them left of -beta (Chilali and Gahinet's half-plane region).
    Minimises rho^2, subject to rho^2 <= rho2_bound when one is given.
    """
    N, l = model.A.shape[0], model.C.shape[0]
    n_v = model.E.shape[1]
    P2 = cp.Variable((N, N), symmetric=True)
    Y2 = cp.Variable((N, l))
    gamma = cp.Variable(nonneg=True)
    fixed = Q2 + K.T @ R @ K + coupling.T @ coupling / alpha + margin * np.eye(N)
    injected = P2 @ model.A - Y2 @ model.C
    lmi = cp.bmat(
        [
            [injected + injected.T + fixed, P2 @ model.E, -Y2 @ D],
            [model.E.T @ P2, -(gamma / young_factor) * np.eye(n_v), np.zeros((n_v, D.shape[1]))],
            [-(Y2 @ D).T, np.zeros((D.shape[1], n_v)), -(gamma / young_factor) * np.eye(D.shape[1])],
        ]
    )
    disk = cp.bmat([[-pole_radius * P2, injected], [injected.T, -pole_radius * P2]])
    constraints = [_sym(lmi) << 0, _sym(disk) << 0, P2 >> margin * np.eye(N)]
    if decay_rate > 0:
        constraints.append(_sym(injected + injected.T + 2.0 * decay_rate * P2) << 0)
    if rho2_bound is not None:
        constraints.append(gamma <= rho2_bound)
    problem = cp.Problem(cp.Minimize(gamma), constraints)

    def solution():
        P2_value = 0.5 * (P2.value + P2.value.T)
        return np.linalg.solve(P2_value, Y2.value), P2_value, float(gamma.value)

    return problem, solution
