"""Section IV.C reference generator: f = R(phi_r, theta_r, psi_r) [0 0 F] and the command filter."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from urts_common.frames import rotation_from_euler
from urts_control.core.reference_generator import AttitudeCommandFilter, ThrustGuard, thrust_and_attitude

GUARD = ThrustGuard(min_lift=1.0, max_tilt=math.radians(60))


@settings(max_examples=200, deadline=None)
@given(fx=st.floats(-20, 20), fy=st.floats(-20, 20), fz=st.floats(2.0, 40), yaw=st.floats(-math.pi, math.pi))
def test_solves_the_papers_three_equations_for_an_upright_force(fx, fy, fz, yaw):
    """Within the tilt limit, R(phi_r, theta_r, psi_r) e3 F reproduces f exactly with psi_r as given."""
    if math.hypot(fx, fy) > fz * math.tan(GUARD.max_tilt):
        return
    out = thrust_and_attitude((fx, fy, fz), yaw, GUARD)
    realized = rotation_from_euler(out.roll, out.pitch, yaw)[:, 2] * out.thrust
    np.testing.assert_allclose(realized, (fx, fy, fz), atol=1e-9)
    assert not out.guarded


def test_thrust_is_the_projection_on_the_current_body_axis():
    body_z = rotation_from_euler(0.1, -0.05, 0.0)[:, 2]
    out = thrust_and_attitude((1.0, 2.0, 15.0), 0.3, GUARD, body_z)
    assert out.thrust == pytest.approx(np.dot((1.0, 2.0, 15.0), body_z))


@pytest.mark.parametrize("force", [(3.0, 0.0, -5.0), (0.0, 4.0, 0.0), (1.0, 1.0, 1e-9)])
def test_downward_or_horizontal_force_is_guarded_to_an_upright_attitude(force):
    out = thrust_and_attitude(force, 0.7, GUARD)
    assert out.guarded
    assert out.force[2] >= GUARD.min_lift
    tilt = math.acos(math.cos(out.roll) * math.cos(out.pitch))  # angle of R e3 from vertical
    assert tilt <= GUARD.max_tilt + 1e-9
    np.testing.assert_allclose(rotation_from_euler(out.roll, out.pitch, 0.7)[:, 2] * out.thrust, out.force, atol=1e-9)


def test_excess_tilt_keeps_the_lift_and_the_heading_of_the_horizontal_force():
    out = thrust_and_attitude((30.0, 30.0, 10.0), 0.0, GUARD)
    assert out.guarded and out.force[2] == pytest.approx(10.0)
    assert out.force[0] == pytest.approx(out.force[1])
    assert math.hypot(out.force[0], out.force[1]) == pytest.approx(10.0 * math.tan(GUARD.max_tilt))


def test_guard_rejects_meaningless_limits():
    with pytest.raises(ValueError):
        ThrustGuard(min_lift=0.0)
    with pytest.raises(ValueError):
        ThrustGuard(min_lift=1.0, max_tilt=math.pi / 2)


def test_filter_outputs_are_value_and_true_derivatives_of_one_signal():
    """(a, a', a'') are one signal and its derivatives: checked with the cubic Hermite rule over each period.

    int_0^T g = T/2 (g0 + g1) + T^2/12 (g0' - g1') is exact up to O(T^5), so a
    mismatch between a sample and its derivatives would show far above the tolerance.
    """
    period = 0.01
    filt = AttitudeCommandFilter(bandwidth=20.0, period=period)
    filt.reset([0.0, 0.0])
    w2, c = filt.omega2, filt.two_zeta_omega
    raw_of = lambda k: np.array([0.3 * math.sin(0.05 * k), -0.2 if k > 50 else 0.1])
    for k in range(300):
        raw = raw_of(k)
        a0, ad0, add0 = filt.output(raw)
        filt.advance(raw)
        a1, ad1 = filt.state[:, 0], filt.state[:, 1]
        add1 = w2 * (raw - a1) - c * ad1  # end of the period, same held input
        jerk0, jerk1 = -w2 * ad0 - c * add0, -w2 * ad1 - c * add1
        hermite = lambda g0, g1, dg0, dg1: 0.5 * period * (g0 + g1) + period**2 / 12 * (dg0 - dg1)
        np.testing.assert_allclose(a1 - a0, hermite(ad0, ad1, add0, add1), atol=1e-6)
        np.testing.assert_allclose(ad1 - ad0, hermite(add0, add1, jerk0, jerk1), atol=1e-4)


def test_filter_converges_to_a_held_command_without_overshoot():
    filt = AttitudeCommandFilter(bandwidth=25.0, period=0.01)
    filt.reset([0.0, 0.0])
    trace = []
    for _ in range(200):
        filt.advance([0.2, -0.1])
        trace.append(filt.state[:, 0].copy())
    trace = np.array(trace)
    np.testing.assert_allclose(trace[-1], [0.2, -0.1], atol=1e-6)
    assert np.all(trace[:, 0] <= 0.2 + 1e-12) and np.all(trace[:, 1] >= -0.1 - 1e-12)  # critically damped
