"""Every synthesised design is checked before it is returned, independently of the solver's own claims.

Closed-loop eigenvalues, positive definite P1 and P2, the observer decay rate asked for, the unsplit
Riccati-like inequality at the solution, and the H-infinity norm from v to z computed by core/hinf.py
(Hamiltonian bisection with a dense sweep) against the certified rho.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from .augmented_system import AugmentedSystem
from .hinf import hinf_norm
from .lmi import closed_loop, derivative_coordinates, riccati_residual

if TYPE_CHECKING:
    from .synthesis import SynthesisResult

#: Relative tolerance on "independent H-infinity norm <= rho".
HINF_RTOL = 1e-4


class SynthesisVerificationError(RuntimeError):
    """The solver returned gains that fail the independent checks; they are not returned."""


def verify_result(aug: AugmentedSystem, result: SynthesisResult) -> SynthesisResult:
    """Fill in and enforce the independent checks; raise SynthesisVerificationError on failure.

    Eigenvalues and the H-infinity norm are computed in the window coordinates of
    the contract (independently of the derivative coordinates the LMIs used);
    the Riccati-like residual is evaluated where P2 lives, in derivative
    coordinates (a congruence, so its sign is coordinate-free).
    """
    start = time.perf_counter()
    D = np.diag(result.measurement_noise)
    A_t, G_t, C_z = closed_loop(aug, result.K, result.L, result.Q1, result.Q2, result.R, D)
    result.closed_loop_eigs = np.linalg.eigvals(A_t)
    model = derivative_coordinates(aug)
    T = model.transform
    result.lmi_residual = riccati_residual(
        model,
        result.K,
        result.details["L_derivative_coordinates"],
        result.P1,
        result.P2,
        result.rho,
        result.Q1,
        T.T @ result.Q2 @ T,
        result.R,
        D,
    )
    failures = []
    if np.max(result.closed_loop_eigs.real) >= 0:
        failures.append(f"closed loop not Hurwitz (max real part {np.max(result.closed_loop_eigs.real):.3g})")
    if min(np.min(np.linalg.eigvalsh(result.P1)), np.min(np.linalg.eigvalsh(result.P2))) <= 0:
        failures.append("P1 or P2 not positive definite")
    if result.observer_decay_rate > 0:
        slowest = np.max(np.linalg.eigvals(aug.A - result.L @ aug.C).real)
        if slowest > -result.observer_decay_rate * (1 - 1e-6):
            failures.append(
                f"an observer pole has real part {slowest:.4g} > -{result.observer_decay_rate:g} (the asked decay rate)"
            )
    if result.lmi_residual >= 0:
        failures.append(f"Riccati-like inequality violated at the solution (max eigenvalue {result.lmi_residual:.3g})")
    if not failures:
        norm = hinf_norm(A_t, G_t, C_z, rtol=HINF_RTOL / 10)
        result.hinf_norm, result.hinf_sweep_peak = norm.value, norm.sweep_peak
        result.details["peak_frequency_rad_s"] = norm.peak_frequency
        if norm.value > result.rho * (1 + HINF_RTOL):
            failures.append(f"independent H-infinity norm {norm.value:.6g} exceeds rho = {result.rho:.6g}")
    result.verify_time_s = time.perf_counter() - start
    if failures:
        result.status = "verification failed"
        raise SynthesisVerificationError("; ".join(failures))
    result.status = "verified"
    return result
