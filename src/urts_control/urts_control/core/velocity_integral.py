"""The int x row of eq. (9) as the deployed controller measures it, shared by the node and the simulator.

The paper measures int x with its own sensor; neither the sim nor a vehicle
has one. Built from the position measurement, int e carries the same bias as
e, and a constant position attack cannot be told from a true offset held by
an actuator fault (the estimate decays while the attack lasts). Built from the
velocity, it is independent of the position channel as eq. (9) assumes. It is
not fault-free: it integrates the velocity *as measured*, so a velocity fault
or noise enters it twice integrated, and the start pose is the first measured
one.

What that costs (:func:`velocity_integral_loop`): the error of the integrated
velocity, x_v - x, is moved by the velocity's noise and faults (and by the
trapezoid rule, where the motion within a period is not that of held inputs)
and by nothing the controller does, while the integral action regulates x_v,
not x. The sampled loop therefore keeps one mode at z = 1 per DOF and no finite
H-infinity norm: the certificate of core/sampled_data.py holds for the paper's
int x sensor only. The velocity noise reaches those modes directly, the faults'
derivatives only through the faults' motion within a period
(:func:`certify_velocity_integral` says below which frequency each matters).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import schur

from .hinf import decoupled_parts
from .lmi import closed_loop, noise_matrix
from .observer import DiscreteObserver, zoh
from .sampled_data import discrete_hinf_norm

#: |z| within this of 1 counts as on the unit circle (the structural modes come out at 1 +- 2e-15)
UNIT_CIRCLE_TOL = 1e-9

#: How the controller obtains int x: from the measured velocity (deployed), or by integrating the measured
#: position error (the controller's own ErrorIntegrator; no int x measurement at all).
INTEGRAL_SOURCES = ("velocity", "position")
DEPLOYED_INTEGRAL_SOURCE = "velocity"


class VelocityIntegralSensor:
    """int x from the measured velocity: x_v = x_0 + int x', then int x_v (trapezoids at the stamps)."""

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        """Start again from the next measured pose."""
        self._last = None  # (t, x_v, x') of the previous stamp
        self.value = None

    def update(self, t: float, position, velocity) -> np.ndarray:
        velocity = np.asarray(velocity, dtype=float)
        if self._last is None:
            self.value = np.zeros_like(velocity)
            x_v = np.array(position, dtype=float)
        else:
            t_last, x_last, v_last = self._last
            dt = t - t_last
            x_v = x_last + 0.5 * dt * (v_last + velocity)
            self.value = self.value + 0.5 * dt * (x_last + x_v)
        self._last = (t, x_v, velocity)
        return self.value


def _rows_reading(aug, c0_row) -> np.ndarray:
    """Rows of C_bar whose plant part is the C0 row ``c0_row`` (one per DOF, eq. (26)); empty if C0 has none."""
    matches = [a for a, row in enumerate(np.asarray(aug.C0, dtype=float)) if tuple(row) == c0_row]
    return matches[0] * aug.n_dof + np.arange(aug.n_dof) if matches else np.zeros(0, dtype=int)


def velocity_integral_loop(aug, K, L, period: float, E, D) -> tuple[np.ndarray, np.ndarray]:
    """observer.sampled_loop with the integral row built from the measured velocity, as VelocityIntegralSensor does.

    The integral rows of y no longer read the plant's int e: the controller's int e is the trapezoid of
    p = x_v - r, itself the trapezoid of the velocity samples mu (the velocity rows of y with their noise and
    faults; e' itself where C0 measures no velocity). So x_bar's int e entries stand for that integral, and the
    loop's state is s_k = [x_bar_k; e_hat_k; p_k; mu_k] (mu_k: the last velocity sample, which the next trapezoid
    needs). The integral rows have no noise of their own; their noise columns are dropped.

    Returns
    -------
    transition, inputs : ndarray
        s_{k+1} = transition s_k + inputs [v_k; eta_{k+1}], eta without the integral rows' entries.
    """
    n, N, m = aug.n_dof, aug.n_states, aug.n_inputs
    integral_rows, velocity_rows = _rows_reading(aug, (1.0, 0.0, 0.0)), _rows_reading(aug, (0.0, 0.0, 1.0))
    if integral_rows.size == 0:
        raise ValueError("C0 measures no int e: there is no integral row to build from the velocity")
    int_e, de = (aug.plant.start + component * n + np.arange(n) for component in (0, 2))
    plant_step, plant_inputs = zoh(aug.A, np.hstack((aug.B, E)), period)
    observer = DiscreteObserver.from_continuous(aug.A, aug.B, aug.C, L, period)
    gamma_u, gamma_y = observer.input_gain[:, :m], observer.input_gain[:, m:]
    n_v, n_eta = E.shape[1], D.shape[1]
    x, estimate, p, mu = (slice(start, start + size) for start, size in ((0, N), (N, N), (2 * N, n), (2 * N + n, n)))
    size, half = 2 * N + 2 * n, 0.5 * period

    def rows(count):  # (map from s_k, map from [v_k; eta_{k+1}]) of count next-period quantities
        return np.zeros((count, size)), np.zeros((count, n_v + n_eta))

    x_next, x_next_w = rows(N)
    x_next[:, x], x_next[:, estimate] = plant_step, plant_inputs[:, :m] @ K
    x_next_w[:, :n_v] = plant_inputs[:, m:]
    noise = np.hstack((np.zeros((D.shape[0], n_v)), D))
    if velocity_rows.size:
        mu_next, mu_next_w = aug.C[velocity_rows] @ x_next, aug.C[velocity_rows] @ x_next_w + noise[velocity_rows]
    else:
        mu_next, mu_next_w = x_next[de], x_next_w[de]
    p_next, p_next_w = rows(n)
    p_next[:, p], p_next[:, mu] = np.eye(n), half * np.eye(n)
    p_next, p_next_w = p_next + half * mu_next, p_next_w + half * mu_next_w
    x_next[int_e] = half * p_next
    x_next[int_e, int_e] += 1.0
    x_next[int_e, np.r_[p]] += half  # each DOF's int e with its own p
    x_next_w[int_e] = half * p_next_w
    noise[integral_rows] = 0.0
    y_next, y_next_w = aug.C @ x_next, aug.C @ x_next_w + noise
    estimate_next = gamma_y @ y_next
    estimate_next[:, estimate] += observer.transition + gamma_u @ K
    transition = np.vstack((x_next, estimate_next, p_next, mu_next))
    inputs = np.vstack((x_next_w, gamma_y @ y_next_w, p_next_w, mu_next_w))
    to_error = np.eye(size)  # xhat -> e_hat = x_bar - xhat, its own inverse
    to_error[estimate, x], to_error[estimate, estimate] = np.eye(N), -np.eye(N)
    kept_noise = np.setdiff1d(np.arange(n_v + n_eta), n_v + integral_rows)
    return to_error @ transition @ to_error, (to_error @ inputs)[:, kept_noise]


def _inside_and_on_unit_circle(a, b, c, period: float) -> tuple[float, float]:
    """(H-infinity norm of the modes inside the unit circle, sigma_max of the residue at z = 1 of those on it).

    In a real Schur basis ordered inside-first, a = [[a11, a12], [0, I]] (the modes on the circle sit at z = 1 and
    do not interact), and near z = 1 the path through them is (c2 + c1 (I - a11)^-1 a12) b2 / (z - 1).
    """
    schur_form, basis, n_inside = schur(a, output="real", sort=lambda re, im: np.hypot(re, im) < 1 - UNIT_CIRCLE_TOL)
    inside, on = slice(0, n_inside), slice(n_inside, None)
    if not np.allclose(schur_form[on, on], np.eye(a.shape[0] - n_inside), rtol=0, atol=UNIT_CIRCLE_TOL):
        raise ValueError("the modes on the unit circle are not uncoupled modes at z = 1")
    b_s, c_s = basis.T @ b, c @ basis
    a11 = schur_form[inside, inside]
    through = c_s[:, on] + c_s[:, inside] @ np.linalg.solve(np.eye(n_inside) - a11, schur_form[inside, on])
    residue = float(np.linalg.norm(through @ b_s[on], ord=2)) if n_inside < a.shape[0] else 0.0
    norm = discrete_hinf_norm(a11, b_s[inside], c_s[:, inside], period).value if n_inside else 0.0
    return norm, residue


def certify_velocity_integral(spec, design, period: float) -> dict:
    """velocity_integral_loop beside sampled_data.certify_design's loop, for a DesignSpec and its GainDesign.

    Its modes on the unit circle (one per DOF) make every H-infinity norm of it infinite. Reported instead, per
    channel (all of w, v alone, eta alone): the norm of the loop without them, and the frequency below which they
    alone exceed it, residue / (T norm), since |e^{j w T} - 1| = w T near z = 1.
    """
    aug = design.aug
    Q1, Q2, R = spec.weights(aug.n_states)
    D = noise_matrix(aug.n_outputs, spec.measurement_noise)
    _, _, C_z = closed_loop(aug, design.K, design.L, Q1, Q2, R, D)
    transition, inputs = velocity_integral_loop(aug, design.K, design.L, period, aug.E, D)
    kept = np.setdiff1d(np.arange(transition.shape[0]), np.arange(aug.f1.start, aug.n_states))
    loop, loop_inputs = transition[np.ix_(kept, kept)], inputs[kept]
    output = np.hstack((C_z, np.zeros((C_z.shape[0], 2 * aug.n_dof))))
    moduli = np.abs(np.linalg.eigvals(loop))
    channels = {
        "total": slice(None),
        "from_disturbance": slice(0, aug.n_disturbances),
        "from_noise": slice(aug.n_disturbances, None),
    }
    without, dominate = {}, {}
    for name, columns in channels.items():
        figures, computed = [], {}
        for states, ins, outs in decoupled_parts(loop, loop_inputs[:, columns], output):
            part = (
                loop[np.ix_(states, states)],
                loop_inputs[:, columns][np.ix_(states, ins)],
                output[np.ix_(outs, states)],
            )
            key = tuple(m.tobytes() for m in part) + tuple(m.shape for m in part)
            if key not in computed:
                computed[key] = _inside_and_on_unit_circle(*part, period)
            figures.append(computed[key])
        without[name] = max(norm for norm, _ in figures)
        dominate[name] = max(residue for _, residue in figures) / (period * without[name])
    return {
        "spectral_radius": float(moduli.max()),
        "modes_on_unit_circle": int(np.sum(moduli > 1 - UNIT_CIRCLE_TOL)),
        "sampled_without_unit_circle_modes": without,
        "unit_circle_modes_dominate_below_rad_s": dominate,
    }
