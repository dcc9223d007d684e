"""Agent models of eq. (8) and the feedback linearization (21)."""

import numpy as np
import pybullet
import pytest
from scipy.integrate import solve_ivp

from urts_common.robots import BipedParams, QuadrotorParams
from urts_common.urdf import biped_urdf_file
from urts_control.core.agents import (
    BipedModel,
    UavModel,
    euler_rate_matrix,
    feedback_linearization,
    realized_feedback,
)

RNG = np.random.default_rng(3)


def test_uav_hover_needs_exactly_the_weight():
    params = QuadrotorParams()
    for reading in ("rigid_body", "paper"):
        model = UavModel(params, reading)
        x = np.array([1.0, 2.0, 3.0, 0.0, 0.0, 0.4])
        u = feedback_linearization(model.mass_matrix(x), model.bias_forces(x, np.zeros(6)), np.zeros(6), np.zeros(6))
        np.testing.assert_allclose(u, [0, 0, params.mass * params.gravity, 0, 0, 0], atol=1e-12)


def test_uav_rigid_body_reading_is_the_body_rate_dynamics():
    """tau = M(Theta) Theta'' + H equals J w' + w x J w + K_tau w along a real motion (w' by differencing)."""
    params = QuadrotorParams()
    model = UavModel(params, "rigid_body")
    J, K_tau = np.diag(params.inertia), np.diag(params.drag_torque)
    for _ in range(20):
        angles0 = RNG.uniform(-0.6, 0.6, 3)
        rates = RNG.uniform(-2, 2, 3)
        accelerations = RNG.uniform(-5, 5, 3)
        angles_at = lambda t: angles0 + rates * t + 0.5 * accelerations * t * t
        omega_at = lambda t: euler_rate_matrix(*angles_at(t)[:2]) @ (rates + accelerations * t)
        dt = 1e-6
        omega, omega_dot = omega_at(0.0), (omega_at(dt) - omega_at(-dt)) / (2 * dt)
        expected = J @ omega_dot + np.cross(omega, J @ omega) + K_tau @ omega
        x, xd = np.r_[0, 0, 0, angles0], np.r_[0, 0, 0, rates]
        torque = model.mass_matrix(x)[3:, 3:] @ accelerations + model.bias_forces(x, xd)[3:]
        np.testing.assert_allclose(torque, expected, rtol=1e-6, atol=1e-8)


def test_uav_readings_agree_at_level_attitude_at_rest():
    params = QuadrotorParams()
    rigid, paper = UavModel(params, "rigid_body"), UavModel(params, "paper")
    x = np.zeros(6)
    np.testing.assert_allclose(rigid.mass_matrix(x), paper.mass_matrix(x))
    np.testing.assert_allclose(rigid.bias_forces(x, np.zeros(6)), paper.bias_forces(x, np.zeros(6)))


def test_uav_rejects_unknown_rotational_reading():
    with pytest.raises(ValueError, match="rotational_model"):
        UavModel(QuadrotorParams(), "quaternion")


def test_body_and_euler_rates_round_trip():
    angles = np.array([0.3, -0.4, 2.0])
    rates = np.array([0.5, -1.0, 0.2])
    np.testing.assert_allclose(UavModel.euler_rates(angles, UavModel.body_rates(angles, rates)), rates)


def test_feedback_linearization_makes_the_error_a_double_integrator():
    """Eq. (24) with no disturbance and x_e = x: the plant's x'' equals r'' + u_fb."""
    model = UavModel(QuadrotorParams())
    x, xd = np.r_[RNG.normal(size=3), RNG.uniform(-0.5, 0.5, 3)], RNG.normal(size=6)
    r_dd, u_fb = RNG.normal(size=6), RNG.normal(size=6)
    mass, bias = model.mass_matrix(x), model.bias_forces(x, xd)
    u = feedback_linearization(mass, bias, r_dd, u_fb)
    x_dd = np.linalg.solve(mass, u - bias)
    np.testing.assert_allclose(x_dd, r_dd + u_fb, atol=1e-10)
    np.testing.assert_allclose(realized_feedback(mass, bias, r_dd, u), u_fb, atol=1e-10)


# ------------------------------------------------------------------ biped


@pytest.fixture(scope="module")
def undamped_biped():
    model = BipedModel(BipedParams(joint_damping=0.0))
    yield model
    model.close()


def _potential(q, params=BipedParams()):
    """V(q) = sum m_i g z_i(q) from link CoM heights, computed in a separate pybullet client."""
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(
            biped_urdf_file(params),
            useFixedBase=True,
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )
        for j, angle in enumerate(q):
            pybullet.resetJointState(body, j, float(angle), physicsClientId=client)
        energy = 0.0
        for link in range(pybullet.getNumJoints(body, physicsClientId=client)):
            mass = pybullet.getDynamicsInfo(body, link, physicsClientId=client)[0]
            z = pybullet.getLinkState(body, link, computeForwardKinematics=1, physicsClientId=client)[0][2]
            energy += mass * 9.81 * z
        return energy
    finally:
        pybullet.disconnect(client)


def test_biped_mass_matrix_is_symmetric_positive_definite(undamped_biped):
    q = RNG.uniform(-0.5, 0.5, 12)
    q[[3, 9]] = 0.8  # knees bent
    M = undamped_biped.mass_matrix(q)
    assert M.shape == (12, 12)
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    assert np.min(np.linalg.eigvalsh(M)) > 0


def test_biped_gravity_term_is_the_gradient_of_the_potential(undamped_biped):
    q = np.array([0.1, 0.2, -0.4, 0.8, -0.4, 0.1, -0.1, -0.1, 0.3, 0.5, 0.2, 0.0])
    gravity = undamped_biped.bias_forces(q, np.zeros(12))
    step = 1e-5
    gradient = [(_potential(q + step * e) - _potential(q - step * e)) / (2 * step) for e in np.eye(12)]
    np.testing.assert_allclose(gravity, gradient, atol=2e-5)
    assert np.max(np.abs(gravity)) > 0.1  # the test is not vacuous: the bent legs feel gravity


def test_biped_free_motion_conserves_energy(undamped_biped):
    """x'' = -M^-1 H with no damping keeps KE + PE constant: C(q, q') q' is right, not only G."""
    model = undamped_biped
    q0 = np.array([0.0, 0.1, -0.3, 0.6, -0.3, 0.0, 0.0, -0.1, -0.3, 0.6, -0.3, 0.0])
    qd0 = RNG.uniform(-1.0, 1.0, 12)

    def rhs(_, s):
        q, qd = s[:12], s[12:]
        return np.r_[qd, np.linalg.solve(model.mass_matrix(q), -model.bias_forces(q, qd))]

    def energy(s):
        q, qd = s[:12], s[12:]
        return 0.5 * qd @ model.mass_matrix(q) @ qd + _potential(q)

    sol = solve_ivp(rhs, (0.0, 0.3), np.r_[q0, qd0], rtol=1e-10, atol=1e-10)
    start, end = energy(sol.y[:, 0]), energy(sol.y[:, -1])
    kinetic = 0.5 * qd0 @ model.mass_matrix(q0) @ qd0
    assert abs(end - start) < 1e-4 * kinetic
    assert np.max(np.abs(sol.y[:12, -1] - q0)) > 0.05  # it really moved


def test_biped_armature_adds_to_the_diagonal_of_the_mass_matrix_only():
    q = np.linspace(-0.3, 0.3, 12)
    q[[3, 9]] = 0.8
    rigid, driven = BipedModel(BipedParams()), BipedModel(BipedParams(joint_armature=0.01))
    np.testing.assert_allclose(driven.mass_matrix(q) - rigid.mass_matrix(q), 0.01 * np.eye(12), atol=1e-12)
    np.testing.assert_allclose(driven.bias_forces(q, np.ones(12)), rigid.bias_forces(q, np.ones(12)), atol=1e-12)


def test_biped_bias_includes_joint_damping():
    damped, undamped = BipedModel(BipedParams(joint_damping=0.5)), BipedModel(BipedParams(joint_damping=0.0))
    q, qd = np.full(12, 0.1), RNG.normal(size=12)
    np.testing.assert_allclose(damped.bias_forces(q, qd) - undamped.bias_forces(q, qd), 0.5 * qd, atol=1e-9)
    damped.close(), undamped.close()
