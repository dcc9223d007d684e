"""Sampled-data certification: the H-infinity norm of the loop as it runs at the control period (issue 14, 4-5).

The synthesis certifies the continuous closed loop (19) in x_t = [e; e_hat]
against performance (20). What runs is discrete: the plant (16) under a
zero-order hold, the exact-ZOH observer (28) fed the newest sample, and
u_k = K xhat_k (eq. (18)) held over the period (observer.sampled_loop). Here
that loop's H-infinity norm from w = [v; eta] (v held over each period, eta
on each sample) to the sampled z_k = [Q1^1/2 e_k; Q2^1/2 e_hat_k; R^1/2 u_net,k]
is computed by two methods that share no code with the synthesis or with each
other's test:

* :func:`discrete_hinf_norm_pencil`: bisection on gamma with the symplectic
  pencil (the discrete-time counterpart of the Hamiltonian test in hinf.py). For
  a Schur-stable A, gamma > ||G||_inf iff the pencil has no eigenvalue on the
  unit circle; a candidate crossing only counts when the gain there confirms it.
* :func:`peak_gain_unit_circle`: sigma_max(G(e^{j theta})) on a dense grid of
  the unit circle, refined near the peak by a bounded scalar optimiser: a lower
  bound.

As in the continuous certificate, the fault-model states of x_bar are
exogenous and left out. In continuous time that is exact (K_F1 = -C1 cancels
the fault at every instant). Sampled, the cancellation and the measurement are
held over a period while the fault moves: a constant fault still drops out
exactly, but a ramp leaves a steady offset of order T (:func:`fault_rate_offsets`),
so the gain from v = f^(p) to z, fault states counted, is unbounded for p >= 2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eig

from .hinf import (
    HinfNorm,
    UnstableSystemError,
    bisect_norm,
    cross_checked,
    hinf_norm,
    norm_by_parts,
    refined_peak,
    transfer_gain,
)
from .lmi import closed_loop, noise_matrix
from .observer import sampled_loop
from .verification import HINF_RTOL


def _require_schur_stable(A) -> np.ndarray:
    poles = np.linalg.eigvals(A)
    if poles.size and np.max(np.abs(poles)) >= 1:
        worst = poles[np.argmax(np.abs(poles))]
        raise UnstableSystemError(
            f"A is not Schur stable (eigenvalue {worst:.4g}, modulus {abs(worst):.6g}): the H-infinity norm is infinite"
        )
    return poles


def unit_circle_gain(A, B, C, thetas) -> np.ndarray:
    """sigma_max(C (e^{j theta} I - A)^-1 B) for each theta (rad per sample)."""
    return transfer_gain(A, B, C, np.exp(1j * np.asarray(thetas, dtype=float)))


def peak_gain_unit_circle(A, B, C, n_points: int = 2000) -> tuple[float, float]:
    """Dense-sweep lower bound (peak gain, its theta in rad per sample) of ||C (zI - A)^-1 B||_inf.

    The grid is logarithmic in theta from well below the slowest pole's
    continuous-equivalent rate |log lambda| up to pi, plus 0, pi and every
    pole's angle, so a lightly damped pole near the unit circle is not missed.
    """
    poles = _require_schur_stable(A)
    rates = np.abs(np.log(poles[np.abs(poles) > 0].astype(complex)))
    low = min(1e-3 * (rates.min() if rates.size else 1.0), 1e-3 * np.pi)
    thetas = np.unique(
        np.concatenate([[0.0, np.pi], np.abs(np.angle(poles)), np.logspace(np.log10(low), np.log10(np.pi), n_points)])
    )
    return refined_peak(lambda theta: unit_circle_gain(A, B, C, theta), thetas, lambda theta: 1e-10 * max(theta, 1e-3))


def _below_norm(A, B, C, gamma: float, circle_tol: float) -> bool:
    """True when gamma < ||G||_inf is certified by direct evaluation of the gain on the unit circle.

    gamma is a singular value of G(z) = C (zI - A)^-1 B at |z| = 1 iff z is a
    generalised eigenvalue of the symplectic pencil (x, q the state and the
    scaled costate)

        z [[I, 0], [C'C / gamma, A']] - [[A, B B' / gamma], [0, I]],

    from z x = A x + B w, q = z (A' q + C' z_out / gamma), w = B' q / gamma.
    Eigenvalues within circle_tol of the unit circle are candidates; the gain
    is evaluated at their angles and at the midpoints between consecutive ones,
    and gamma is below the norm only if some value reaches gamma.
    """
    n = A.shape[0]
    pencil_right = np.block([[A, B @ B.T / gamma], [np.zeros((n, n)), np.eye(n)]])
    pencil_left = np.block([[np.eye(n), np.zeros((n, n))], [C.T @ C / gamma, A.T]])
    alpha, beta = eig(pencil_right, pencil_left, right=False, homogeneous_eigvals=True)
    finite = np.abs(beta) > 0
    modulus_gap = np.abs(np.abs(alpha) - np.abs(beta)) <= circle_tol * np.maximum(np.abs(alpha), np.abs(beta))
    candidates = alpha[finite & modulus_gap] / beta[finite & modulus_gap]
    thetas = np.unique(np.abs(np.angle(candidates)))
    if thetas.size == 0:
        return False
    probes = np.concatenate([thetas, 0.5 * (thetas[1:] + thetas[:-1])])
    return bool(np.max(unit_circle_gain(A, B, C, probes)) >= gamma * (1 - 1e-12))


def discrete_hinf_norm_pencil(A, B, C, rtol: float = 1e-6, circle_tol: float = 1e-3) -> float:
    """Upper bound within relative rtol of ||C (zI - A)^-1 B||_inf by bisection on the symplectic pencil.

    Parameters
    ----------
    A, B, C : ndarray
        x_{k+1} = A x_k + B w_k, z_k = C x_k, with A Schur stable.
    rtol : float
        Relative width of the final bracket.
    circle_tol : float
        How near the unit circle (relative) a pencil eigenvalue must lie to be checked as a crossing. With poles
        near z = 1 and a peak at small theta the true crossings come out up to 1.3e-4 off the circle (the UAV
        loop at T = 1 ms); a loose band only adds gain evaluations, never a false lower bound.

    Raises
    ------
    UnstableSystemError
        A has an eigenvalue on or outside the unit circle.
    """
    A, B, C = (np.asarray(m, dtype=float) for m in (A, B, C))
    poles = _require_schur_stable(A)
    if B.size == 0 or C.size == 0:
        return 0.0
    lower = float(np.max(unit_circle_gain(A, B, C, np.concatenate([[0.0, np.pi], np.abs(np.angle(poles))]))))
    if lower == 0.0:
        return 0.0
    return bisect_norm(lambda gamma: _below_norm(A, B, C, gamma, circle_tol), lower, rtol)


def discrete_hinf_norm(A, B, C, period: float = 1.0, rtol: float = 1e-6, sweep_points: int = 2000) -> HinfNorm:
    """H-infinity norm of a discrete system by pencil bisection, cross-checked by a unit-circle sweep, part by part.

    The system is split into its decoupled parts first (hinf.decoupled_parts:
    the norm of a block-diagonal system is its largest block's). Schur
    stability is checked on the whole A. ``peak_frequency`` is theta / period
    (rad/s for a period in seconds). Raises RuntimeError if a part's sweep
    exceeds its bisection bound beyond rtol.
    """
    A, B, C = (np.asarray(m, dtype=float) for m in (A, B, C))
    _require_schur_stable(A)

    def part_norm(a, b, c):
        peak, theta = peak_gain_unit_circle(a, b, c, sweep_points)
        return cross_checked(discrete_hinf_norm_pencil(a, b, c, rtol=rtol), peak, theta / period, rtol)

    return norm_by_parts(A, B, C, part_norm)


# ------------------------------------------------------------------ the shipped loop


@dataclass(frozen=True)
class ChannelNorms:
    """H-infinity norms of one closed loop from all of w = [v; eta] and from each part of it.

    ``disturbance`` is the gain from v alone (the faults' p-th derivatives of
    eq. (14) for the FTC, d3 for the baseline), ``noise`` from the measurement
    noise eta alone. sigma_max([G_v, G_eta]) lies between the larger of the two
    and their root-sum-square at every frequency, so ``total`` does too.
    """

    total: float
    disturbance: float
    noise: float
    peak_frequency: float  # rad/s where the total peaks


@dataclass(frozen=True)
class SampledDataCertificate:
    """The continuous certificate beside the sampled loop's figures at ``period``."""

    period: float
    rho: float  # the synthesis' attenuation level of (20)
    continuous: ChannelNorms  # closed loop (19), from hinf.py
    sampled: ChannelNorms  # the discretised loop as it runs
    spectral_radius: float  # of the sampled loop, fault states left out
    fault_rate_offset: float  # worst steady |z| per unit/s of fault rate (fault_rate_offsets)

    @property
    def within_rho(self) -> bool:
        """The sampled norm meets rho at the synthesis' own verification tolerance."""
        return self.sampled.total <= self.rho * (1 + HINF_RTOL)

    @property
    def gap(self) -> float:
        """Relative excess of the sampled norm over the continuous one."""
        return self.sampled.total / self.continuous.total - 1.0

    def as_dict(self) -> dict:
        def channels(norms: ChannelNorms) -> dict:
            return {
                "total": norms.total,
                "from_disturbance": norms.disturbance,
                "from_noise": norms.noise,
                "peak_frequency_rad_s": norms.peak_frequency,
            }

        return {
            "period_s": self.period,
            "rho": self.rho,
            "continuous": channels(self.continuous),
            "sampled": channels(self.sampled),
            "sampled_within_rho": self.within_rho,
            "gap_sampled_vs_continuous": self.gap,
            "spectral_radius": self.spectral_radius,
            "fault_rate_offset": self.fault_rate_offset,
        }


def _channel_norms(norm, A, G, C_z, n_disturbances: int) -> ChannelNorms:
    total = norm(A, G, C_z)
    return ChannelNorms(
        total.value,
        norm(A, G[:, :n_disturbances], C_z).value,
        norm(A, G[:, n_disturbances:], C_z).value,
        total.peak_frequency,
    )


def _fault_states(aug) -> np.ndarray:
    return np.arange(aug.f1.start, aug.n_states)


def fault_rate_offsets(aug, K, L, period: float, output_map) -> np.ndarray:
    """Steady |z| of the sampled loop per unit/s of each fault channel's rate (a ramp fault), fault states kept.

    A fault channel's window (eq. (14)) holds f(t), f(t - h), ...; a unit ramp
    is the window r_j = -j h advancing by T (1, 1, ...) per period. With the
    loop's other states q_k = a + k b under F_k = r + k T c, b solves
    (I - M) b = T N c and a solves (I - M) a = N r - b (M the loop without the
    fault states, N their coupling into it). N c = 0: a constant fault drops out
    at every sample, so b = 0 and z settles at C_z a, which is of order T: the
    held cancellation and the held sample lag the moving fault by part of a period.
    Actuator channels come first (one per DOF), then sensor channels, in the
    order of aug.sensor_fault_rows.
    """
    fault = _fault_states(aug)
    if fault.size == 0:
        return np.zeros(0)
    transition, _ = sampled_loop(
        aug.A, aug.B, aug.C, K, L, period, np.zeros((aug.n_states, 0)), np.zeros((aug.n_outputs, 0))
    )
    rest = np.setdiff1d(np.arange(transition.shape[0]), fault)
    loop, coupling = transition[np.ix_(rest, rest)], transition[np.ix_(rest, fault)]
    channels = [
        (aug.f1.start + np.arange(aug.p1) * aug.n_dof + i, aug.p1) for i in range(aug.n_dof) if aug.actuator_faults
    ]
    channels += [
        (aug.f2.start + np.arange(aug.p2) * aug.n_sensor_faults + j, aug.p2) for j in range(aug.n_sensor_faults)
    ]
    offsets = []
    resolvent = np.eye(rest.size) - loop
    for rows, window in channels:
        constant, ramp = np.zeros(fault.size), np.zeros(fault.size)
        constant[rows - fault[0]] = 1.0
        ramp[rows - fault[0]] = -aug.h * np.arange(window)
        drift = np.linalg.solve(resolvent, period * coupling @ constant)
        offsets.append(np.linalg.norm(output_map @ np.linalg.solve(resolvent, coupling @ ramp - drift)))
    return np.array(offsets)


def certify_sampled_loop(
    aug, K, L, Q1, Q2, R, D, rho: float, period: float, rtol: float = HINF_RTOL / 10
) -> SampledDataCertificate:
    """Continuous and sampled H-infinity norms of the closed loop, in total and per input channel.

    Parameters
    ----------
    aug : AugmentedSystem
        Eq. (16).
    K, L : ndarray
        The design's gains, eqs. (17)-(18).
    Q1, Q2, R, D : ndarray
        The synthesis' weights on e, e_hat and u_net and the noise scale of y = C x_bar + D eta (eq. (20)).
    rho : float
        The synthesis' attenuation level.
    period : float
        The control period T (s).
    rtol : float
        Relative accuracy of every norm (bisection bracket; the sweeps must not exceed it).

    Raises
    ------
    UnstableSystemError
        The sampled loop, fault states left out, is not Schur stable.
    """
    A_t, G_t, C_z = closed_loop(aug, K, L, Q1, Q2, R, D)
    n_v = aug.n_disturbances
    continuous = _channel_norms(lambda a, g, c: hinf_norm(a, g, c, rtol=rtol), A_t, G_t, C_z, n_v)
    transition, inputs = sampled_loop(aug.A, aug.B, aug.C, K, L, period, aug.E, D)
    # without the fault rows of x_bar, s_k = [x_bar_k; e_hat_k] is x_t = [e; e_hat] at the sample, as C_z reads it
    kept = np.setdiff1d(np.arange(transition.shape[0]), _fault_states(aug))
    loop, loop_inputs = transition[np.ix_(kept, kept)], inputs[kept]
    sampled = _channel_norms(
        lambda a, g, c: discrete_hinf_norm(a, g, c, period, rtol=rtol), loop, loop_inputs, C_z, n_v
    )
    offsets = fault_rate_offsets(aug, K, L, period, C_z)
    return SampledDataCertificate(
        period=float(period),
        rho=float(rho),
        continuous=continuous,
        sampled=sampled,
        spectral_radius=float(np.max(np.abs(np.linalg.eigvals(loop)))),
        fault_rate_offset=float(offsets.max()) if offsets.size else 0.0,
    )


def certify_design(spec, design, period: float) -> SampledDataCertificate:
    """:func:`certify_sampled_loop` for a design.DesignSpec and the GainDesign solved from it."""
    aug = design.aug
    Q1, Q2, R = spec.weights(aug.n_states)
    return certify_sampled_loop(
        aug, design.K, design.L, Q1, Q2, R, noise_matrix(aug.n_outputs, spec.measurement_noise), design.rho, period
    )
