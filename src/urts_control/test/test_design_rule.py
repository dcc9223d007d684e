"""The design rule of core/design_rule.py (issue 14, item 3): weights from the model and the control period."""

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from urts_control.core.design_rule import BandwidthRule, bandwidth_weights, model_stiffness, triple_pole_weights
from urts_control.core.synthesis import SynthesisOptions
from urts_control.simulate import parse_spec

CHAIN_A = np.diag([1.0, 1.0], 1)  # [int e, e, de] of eq. (27), per DOF
CHAIN_B = np.array([[0.0], [0.0], [1.0]])


@pytest.mark.parametrize("omega", [3.0, 6.0, 11.0])
def test_triple_pole_weights_put_the_lqr_poles_of_step_one_at_minus_omega(omega):
    q, r = triple_pole_weights(omega)
    alpha = SynthesisOptions.coupling_weight
    P = solve_continuous_are(CHAIN_A, CHAIN_B, np.diag(q) + alpha * np.eye(3), np.array([[r]]))
    K = -(CHAIN_B.T @ P) / r
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(CHAIN_A + CHAIN_B @ K).real), [-omega] * 3, rtol=2e-3)
    np.testing.assert_allclose(K, [[-(omega**3), -3 * omega**2, -3 * omega]], rtol=1e-6)


def test_bandwidths_from_the_period_the_cascade_and_the_model_stiffness():
    rule = BandwidthRule()
    w = bandwidth_weights(0.01, 6, outer_dofs=(0, 1, 2))
    inner = rule.inner_bandwidth_per_rate / 0.01
    assert w.bandwidths == pytest.approx([inner * rule.outer_ratio] * 3 + [inner] * 3)
    assert w.observer_decay_rate == pytest.approx(rule.observer_ratio * inner * rule.outer_ratio)
    assert len(w.q1) == 18 and len(w.r) == 6
    assert w.q1[0] == pytest.approx(triple_pole_weights(inner * rule.outer_ratio)[0][0])  # component-major
    assert w.q1[6 + 3] == pytest.approx(triple_pole_weights(inner)[0][1])
    # halving the period doubles every bandwidth
    assert bandwidth_weights(0.005, 6, (0, 1, 2)).bandwidths == pytest.approx(2 * np.array(w.bandwidths))
    # a DOF stiffer than its PID's K_P = 3 omega^2 gets omega = sqrt(kappa / 3)
    stiff = bandwidth_weights(0.01, 2, stiffness=[0.0, 3 * 20.0**2])
    assert stiff.bandwidths == pytest.approx([inner, 20.0])
    with pytest.raises(ValueError):
        bandwidth_weights(0.0, 2)


class _Pendulum:
    """M = m l^2, H = m g l sin(q): stiffness g / l at q = 0."""

    def mass_matrix(self, q):
        return np.array([[2.0 * 0.5**2]])

    def bias_forces(self, q, qd):
        return np.array([2.0 * 9.81 * 0.5 * np.sin(q[0])])


def test_model_stiffness_of_a_pendulum():
    assert model_stiffness(_Pendulum(), [0.0]) == pytest.approx([9.81 / 0.5], rel=1e-6)


SPEC = {
    "agent": "uav",
    "model": {"preset": "paper"},
    "controller": {"synthesis": {"method": "decomposed", "weights": "bandwidth_rule"}},
    "reference": {"kind": "helix"},
}


def test_a_spec_with_the_rule_gets_its_weights_and_refuses_its_own():
    spec = parse_spec(SPEC)
    w = bandwidth_weights(spec.period, 6, (0, 1, 2), [0.0] * 6)
    assert spec.design.q1 == pytest.approx(w.q1)
    assert spec.design.r == pytest.approx(w.r)
    assert spec.design.observer_decay_rate == pytest.approx(w.observer_decay_rate)
    bad = {**SPEC, "controller": {"synthesis": {"weights": "bandwidth_rule", "R": 0.1, "Q1": {"e": 1}}}}
    with pytest.raises(ValueError) as info:
        parse_spec(bad)
    assert "synthesis.R" in str(info.value) and "synthesis.Q1" in str(info.value)
