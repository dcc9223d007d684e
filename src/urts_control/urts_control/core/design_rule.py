"""A design rule: the synthesis weights of eq. (20) from the model and the control period (issue 14, item 3).

Per DOF the error system (24)-(27) is the chain e = [int e, e, de], e''' = u_fb + d3 (after the feedback
linearization (21)). Step 1 of the synthesis (docs/control.md, section 2) minimises trace(P1) subject to the
Riccati-like inequality of (i) with E_e = 0 (FTC), whose optimum is the LQR of (A, B, Q1 + alpha I, R): alpha I is
the Young weight of the split, added to Q1 in (i). With Q1 + alpha I = diag(q_int, q_e, q_de), the LQR's return
difference on this chain (int e = u / s^3, e = u / s^2, de = u / s) is

    |Delta(j w)|^2 = w^6 + (q_de w^4 + q_e w^2 + q_int) / r,

so Q1 + alpha I = r diag(omega^6, 3 omega^4, 3 omega^2) gives |Delta(j w)|^2 = (w^2 + omega^2)^3: the closed-loop
PID poles of A + B K_e all at s = -omega (critically damped, K_I = omega^3, K_P = 3 omega^2, K_D = 3 omega).
r = 1 / omega^2 keeps the weights and P1 of order omega^4 (larger r: step 1's solver fails at omega near 6-7).

The bandwidths:

* omega_T = ``inner_bandwidth_per_rate`` / T, the innermost loops (every biped joint, the UAV's attitude): 6 rad/s at
  T = 10 ms, 1/16 of the observer's pole disk (SynthesisOptions.observer_pole_radius, 100 rad/s);
* the UAV's position DOFs are the outer loop of Section IV.C's cascade (their virtual force is realised through
  the attitude): ``outer_ratio`` omega_T;
* the model: a DOF whose model stiffness kappa = max |eig(M^-1 dH/dq)| (gravity, eq. (10)) is above its PID's
  K_P = 3 omega^2 gets omega = sqrt(kappa / 3), so that the PID, not the lumped fault of (24), dominates it;
* the observer's decay rate (Chilali-Gahinet half plane, ``observer_decay_rate``): ``observer_ratio`` times the
  slowest loop's omega, so that the fault estimates settle faster than the loops they feed.

The constants were set on the paper's two agents (docs/BENCHMARKS.md, session 15: what failed beside them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .synthesis import SynthesisOptions


@dataclass(frozen=True)
class BandwidthRule:
    """The rule's three constants (module docstring)."""

    inner_bandwidth_per_rate: float = 0.06  # omega_T T: 6 rad/s at 100 Hz
    outer_ratio: float = 0.5  # cascade: outer loops at half the inner loops' bandwidth
    observer_ratio: float = 2.0  # observer decay rate / slowest loop bandwidth


@dataclass(frozen=True)
class RuleWeights:
    """Per DOF bandwidths (rad/s) and the DesignSpec fields they give."""

    bandwidths: tuple
    q1: tuple  # component-major, as DesignSpec.q1: [int e (n); e (n); de (n)]
    r: tuple
    observer_decay_rate: float


def triple_pole_weights(omega: float, coupling_weight: float = SynthesisOptions.coupling_weight) -> tuple:
    """(q_int, q_e, q_de), r of one DOF: Q1 + alpha I = r diag(w^6, 3 w^4, 3 w^2), r = 1/w^2 (poles at -omega)."""
    r = 1.0 / omega**2
    q = (r * omega**6 - coupling_weight, 3.0 * r * omega**4 - coupling_weight, 3.0 * r * omega**2 - coupling_weight)
    if min(q) <= 0:
        raise ValueError(f"bandwidth {omega:g} rad/s is too low for the coupling weight {coupling_weight:g}")
    return q, r


def model_stiffness(model, x, step: float = 1e-5) -> np.ndarray:
    """Per DOF, the largest |eigenvalue| of M(x)^-1 dH/dx (x' = 0) whose eigenvector it dominates: kappa_i.

    Central differences of the model's bias forces H(x, 0) of eq. (10) (gravity and what else depends on x alone).
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    jac = np.zeros((n, n))
    for j in range(n):
        dx = np.zeros(n)
        dx[j] = step
        jac[:, j] = (model.bias_forces(x + dx, np.zeros(n)) - model.bias_forces(x - dx, np.zeros(n))) / (2 * step)
    values, vectors = np.linalg.eig(np.linalg.solve(model.mass_matrix(x), jac))
    owner = np.argmax(np.abs(vectors), axis=0)
    kappa = np.zeros(n)
    for value, i in zip(np.abs(values), owner):
        kappa[i] = max(kappa[i], value)
    return kappa


def bandwidth_weights(
    period: float, n_dof: int, outer_dofs=(), stiffness=None, rule: BandwidthRule = BandwidthRule()
) -> RuleWeights:
    """The rule's weights for ``n_dof`` DOFs at control period ``period`` (module docstring).

    ``outer_dofs``: indices of the DOFs that are the outer loop of a cascade; ``stiffness``: kappa per DOF
    (:func:`model_stiffness`), None for none.
    """
    if period <= 0:
        raise ValueError(f"period must be positive, got {period}")
    inner = rule.inner_bandwidth_per_rate / period
    kappa = np.zeros(n_dof) if stiffness is None else np.asarray(stiffness, dtype=float)
    omegas = [
        max(inner * (rule.outer_ratio if i in outer_dofs else 1.0), math.sqrt(kappa[i] / 3.0)) for i in range(n_dof)
    ]
    per_dof = [triple_pole_weights(w) for w in omegas]
    q1 = tuple(q[k] for k in range(3) for q, _ in per_dof)
    return RuleWeights(tuple(omegas), q1, tuple(r for _, r in per_dof), rule.observer_ratio * min(omegas))
