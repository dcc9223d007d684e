"""CoM from the ZMP reference: 3D-LIPM, its servo form and the LQ preview tracker.

3D-LIPM, eq. (6): x'' = g / z_c (x - p_x), and the same in y. Eq. (7) makes
the CoM jerk u the input of x_bar = [x, x', x''] with the ZMP as output,
p_x = C x_bar, C = [1, 0, -z_c / g]. The system is discretised exactly
(A is nilpotent, so zero-order hold gives a closed form) and the ZMP is made
to track its reference with a discrete LQ tracker with integral action and
preview (Katayama et al. 1985, the steady-state form of the finite-horizon
discrete tracker of Lewis, "Optimal Control", Table 4.4-1, that the paper
cites):

    u[k] = -G_i sum_{i<=k} (p[i] - p_ref[i]) - G_x x_bar[k] - sum_{j=1}^{N} G_d[j] p_ref[k+j]

with the gains from the discrete algebraic Riccati equation of the
incremental system [e; dx] (weights Q_e on the tracking error, Q_x on the
state increment, R on the jerk increment). x and y share the gains.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.linalg import solve_discrete_are

from urts_common.robots import GRAVITY

#: Samples per block of the tracker's block recursion (track_zmp).
TRACKER_BLOCK = 128


def servo_model(com_height: float, dt: float, gravity: float = GRAVITY):
    """Eq. (7) discretised with zero-order hold: (A, B, C) with x[k+1] = A x + B u, p = C x."""
    a = np.array([[1.0, dt, dt * dt / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    b = np.array([[dt**3 / 6.0], [dt * dt / 2.0], [dt]])
    c = np.array([[1.0, 0.0, -com_height / gravity]])
    return a, b, c


@dataclass(frozen=True)
class PreviewParams:
    """Preview-control design: horizon (s), sample time (s) and LQ weights."""

    com_height: float
    dt: float = 0.005
    horizon: float = 1.6
    q_error: float = 1.0
    q_state: float = 0.0
    r_input: float = 1e-6
    gravity: float = GRAVITY

    @property
    def preview_steps(self) -> int:
        return int(round(self.horizon / self.dt))


@dataclass(frozen=True)
class PreviewGains:
    """Gains of the preview tracker and the model they were designed on."""

    params: PreviewParams
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    g_integral: float
    g_state: np.ndarray  # (3,)
    g_preview: np.ndarray  # (N,), G_d[1..N]
    closed_loop: np.ndarray  # (4, 4) incremental closed-loop matrix A_c

    @property
    def spectral_radius(self) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(self.closed_loop))))

    @cached_property
    def tracker_loop(self):
        """(M, N) of the tracker's closed loop in z = [x_bar; e_sum] driven by [p_ref; preview]:

        e_sum' = e_sum + C x_bar - p_ref, u = -G_i e_sum' - G_x x_bar - preview,
        x_bar' = A x_bar + B u.
        """
        b, c = self.b[:, 0], self.c[0]
        gain_x = -self.g_integral * c - self.g_state
        m = np.zeros((4, 4))
        m[:3, :3] = self.a + np.outer(b, gain_x)
        m[:3, 3] = -self.g_integral * b
        m[3, :3] = c
        m[3, 3] = 1.0
        n = np.zeros((4, 2))
        n[:3, 0] = self.g_integral * b
        n[3, 0] = -1.0
        n[:3, 1] = -b
        return m, n

    @cached_property
    def block_response(self):
        """Block recursion of the tracker loop, B = TRACKER_BLOCK samples per block:
        z[k0+i] = M^i z[k0] + sum_{j<i} M^(i-1-j) N v[k0+j] (v = [p_ref; preview]) for i = 0..B,
        as two matrices acting on z[k0] and on the stacked v[k0..k0+B-1]:
        powers (4(B+1), 4) and forced (4(B+1), 2B), rows z[k0+i] stacked."""
        m, n = self.tracker_loop
        block = TRACKER_BLOCK
        powers = np.empty((block + 1, 4, 4))
        powers[0] = np.eye(4)
        for i in range(block):
            powers[i + 1] = m @ powers[i]
        impulse = powers[:block] @ n  # M^i N, (B, 4, 2)
        forced = np.zeros((block + 1, 4, 2 * block))
        for i in range(1, block + 1):
            forced[i, :, : 2 * i] = np.moveaxis(impulse[i - 1 :: -1], 0, 1).reshape(4, 2 * i)
        return powers.reshape(4 * (block + 1), 4), forced.reshape(4 * (block + 1), 2 * block)


def preview_gains(params: PreviewParams) -> PreviewGains:
    """Solve the DARE of the incremental servo system and build G_i, G_x, G_d."""
    a, b, c = servo_model(params.com_height, params.dt, params.gravity)
    # Incremental system state [e[k]; x[k] - x[k-1]], input u[k] - u[k-1].
    a_t = np.block([[np.eye(1), c @ a], [np.zeros((3, 1)), a]])
    b_t = np.vstack([c @ b, b])
    i_t = np.array([[1.0], [0.0], [0.0], [0.0]])
    q_t = np.diag([params.q_error, params.q_state, params.q_state, params.q_state])
    r = np.array([[params.r_input]])
    p = solve_discrete_are(a_t, b_t, q_t, r)
    inv = np.linalg.inv(r + b_t.T @ p @ b_t)
    k = inv @ b_t.T @ p @ a_t
    a_c = a_t - b_t @ k
    n = params.preview_steps
    g_d = np.empty(n)
    x = -a_c.T @ p @ i_t
    g_d[0] = -k[0, 0]
    for j in range(1, n):
        g_d[j] = (inv @ b_t.T @ x)[0, 0]
        x = a_c.T @ x
    return PreviewGains(params, a, b, c, float(k[0, 0]), k[0, 1:].copy(), g_d, a_c)


@dataclass(frozen=True)
class LipmState:
    """Preview-tracker state for each axis: x_bar (3, n_axes) and the error sum (n_axes,)."""

    x: np.ndarray
    error_sum: np.ndarray

    @staticmethod
    def at_rest(position) -> LipmState:
        pos = np.atleast_1d(np.asarray(position, float))
        x = np.zeros((3, pos.size))
        x[0] = pos
        return LipmState(x, np.zeros(pos.size))


@dataclass(frozen=True)
class CoMTrajectory:
    """CoM samples (K, n_axes), k = 0..K-1, and the tracker state that produced them.

    ``error_sum[k]`` is the integral state before sample k's update, so
    ``state(k)`` resumes the tracker exactly at sample k (replanning).
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    zmp: np.ndarray  # cart-table ZMP C x_bar[k] of the produced CoM, eq. (7)
    error_sum: np.ndarray
    final: LipmState

    def state(self, k: int) -> LipmState:
        if k >= len(self.position):
            return self.final
        x = np.stack([self.position[k], self.velocity[k], self.acceleration[k]])
        return LipmState(x, self.error_sum[k].copy())


def track_zmp(gains: PreviewGains, zmp_ref, start: LipmState) -> CoMTrajectory:
    """Run the preview tracker over ``zmp_ref`` (K, n_axes), starting at ``start``.

    The reference is padded with its last value over the preview horizon
    (the robot ends standing there). Sample k of the result is the state
    *before* u[k] is applied, so sample 0 is ``start`` itself.
    """
    ref = np.asarray(zmp_ref, float).reshape(len(zmp_ref), -1)
    k_total, n_axes = ref.shape
    n = gains.params.preview_steps
    padded = np.vstack([ref, np.repeat(ref[-1:], n, axis=0)])
    # The preview term does not depend on the state: compute it for every k at once,
    # preview[k] = sum_j G_d[j] p_ref[k+1+j].
    preview = np.column_stack(
        [np.correlate(padded[1:, axis], gains.g_preview, "valid")[:k_total] for axis in range(n_axes)]
    )
    # The closed loop is linear and time-invariant in z = [x_bar; e_sum]:
    # z[k+1] = M z[k] + N [p_ref[k]; preview[k]]. It runs block by block with
    # precomputed powers of M (exact, no truncation), a few matrix products
    # per block instead of a Python step per sample.
    m_powers, forced = gains.block_response
    block = TRACKER_BLOCK
    z = np.vstack([start.x, start.error_sum[None]])  # (4, n_axes)
    inputs = np.stack([ref, preview], axis=1).reshape(2 * k_total, n_axes)  # rows p_ref[k], preview[k]
    states = np.empty((4 * (k_total + 1), n_axes))  # rows z[k] stacked
    for k0 in range(0, k_total, block):
        n_in = min(block, k_total - k0)
        rows = 4 * (n_in + 1)
        out = m_powers[:rows] @ z + forced[:rows, : 2 * n_in] @ inputs[2 * k0 : 2 * (k0 + n_in)]
        states[4 * k0 : 4 * k0 + rows] = out
        z = out[-4:]
    states = states.reshape(k_total + 1, 4, n_axes)
    history = states[:k_total, :3]
    error_sum = states[:k_total, 3]
    final = LipmState(states[k_total, :3].copy(), states[k_total, 3].copy())
    pos, vel, acc = history[:, 0], history[:, 1], history[:, 2]
    zmp = pos - gains.params.com_height / gains.params.gravity * acc
    return CoMTrajectory(pos, vel, acc, zmp, error_sum, final)
