"""Shared fixtures of the urts_control runtime tests (observer, controller, simulator, node).

``lqr_gains`` builds stabilising K, L for an augmented system in milliseconds
(LQR on the plant block, K_F1 = -C1, K_F2 = 0 as in the synthesis; L by the
dual Riccati equation), so the runtime tests exercise the discretization,
anti-windup and assembly without waiting on an SDP. The H-infinity gains
themselves are tested in test_synthesis.py, and the simulator tests run them.
"""

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from urts_control.core.design import GainDesign


def _lqr_gains(aug, q1=None, r=None, observer_weight=1.0, measurement_weight=1e-4) -> GainDesign:
    n, p = aug.n_dof, aug.plant
    A, B = aug.A[p, p], aug.B[p]
    Q = np.diag(q1) if q1 is not None else np.eye(3 * n)
    R = np.diag(r) if r is not None else np.eye(n)
    K = np.zeros((n, aug.n_states))
    K[:, p] = -np.linalg.solve(R, B.T @ solve_continuous_are(A, B, Q, R))
    if aug.actuator_faults:
        K[:, aug.f1] = -aug.C1
    P = solve_continuous_are(
        aug.A.T, aug.C.T, observer_weight * np.eye(aug.n_states), measurement_weight * np.eye(aug.n_outputs)
    )
    L = P @ aug.C.T / measurement_weight
    return GainDesign(aug, K, L, float("nan"), float("nan"), 0.0, "lqr (test)", "scipy")


@pytest.fixture
def lqr_gains():
    return _lqr_gains


@pytest.fixture(scope="module")
def private_gain_cache(tmp_path_factory):
    """URTS_CACHE_DIR on a fresh folder for the rest of the module: its syntheses run, no shared cache fills."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("URTS_CACHE_DIR", str(tmp_path_factory.mktemp("gains")))
        yield
