"""The pybullet quadrotor obeys eq. (3) for known thrust and torques.

One physics step from a state with non-zero attitude, velocity and body
rates: Bullet integrates velocities with the accelerations of the state at
the start of the step, so (v1 - v0) / dt must equal eq. (3)'s acceleration.
Tolerance: 1e-6 relative to the acceleration scale (float rounding of
pybullet's single step), i.e. the model is reproduced exactly, including
the gyroscopic term omega x J omega and both damping terms.
"""

import numpy as np
import pybullet
import pytest

from urts_common.frames import rotation_from_quaternion as quaternion_matrix
from urts_common.robots import QUADROTOR_PRESETS
from urts_sim_bridge.core.quadrotor import Quadrotor

DT = 1e-3
G = 9.81


@pytest.fixture
def client():
    c = pybullet.connect(pybullet.DIRECT)
    pybullet.setGravity(0, 0, -G, physicsClientId=c)
    pybullet.setPhysicsEngineParameter(fixedTimeStep=DT, physicsClientId=c)
    yield c
    pybullet.disconnect(c)


def eq3_accelerations(params, rotation, velocity, omega_body, command, wind):
    """Linear (world) and angular (body) accelerations of eq. (3) with omega_b for Thetadot."""
    m = params.mass
    J = np.diag(params.inertia)
    F, tau = command[0], np.asarray(command[1:])
    f = rotation @ np.array([0.0, 0.0, F])
    accel = (f + np.array([0, 0, -m * G]) - np.diag(params.drag_force) @ velocity + wind) / m
    alpha = np.linalg.solve(J, tau - np.cross(omega_body, J @ omega_body) - np.diag(params.drag_torque) @ omega_body)
    return accel, alpha


@pytest.mark.parametrize("preset", ["default", "paper"])
@pytest.mark.parametrize(
    "command",
    [(14.7, 0.0, 0.0, 0.0), (20.0, 0.4, -0.3, 0.1), (5.0, -1.0, 0.8, -0.5)],
)
def test_accelerations_match_eq3(client, preset, command):
    params = QUADROTOR_PRESETS[preset]
    quad = Quadrotor(client, params, [0.0, 0.0, 10.0])
    orientation = pybullet.getQuaternionFromEuler([0.2, -0.15, 0.7])
    v0 = np.array([1.5, -0.7, 0.4])
    omega_body = np.array([0.8, -0.5, 1.2])  # a large yaw rate makes omega x J omega matter
    rotation = quaternion_matrix(orientation)
    pybullet.resetBasePositionAndOrientation(quad.body, [0, 0, 10], orientation, physicsClientId=client)
    pybullet.resetBaseVelocity(quad.body, v0.tolist(), (rotation @ omega_body).tolist(), physicsClientId=client)
    wind = np.array([0.3, -0.2, 0.1])

    quad.apply(command, wind)
    pybullet.stepSimulation(physicsClientId=client)
    s = quad.state()

    accel, alpha = eq3_accelerations(params, rotation, v0, omega_body, command, wind)
    measured_accel = (s.linear_velocity - v0) / DT
    measured_alpha = rotation.T @ (s.angular_velocity - rotation @ omega_body) / DT
    np.testing.assert_allclose(measured_accel, accel, rtol=0, atol=1e-6 * max(1.0, np.abs(accel).max()))
    np.testing.assert_allclose(measured_alpha, alpha, rtol=0, atol=1e-6 * max(1.0, np.abs(alpha).max()))


def test_inputs_saturate_at_limits(client):
    params = QUADROTOR_PRESETS["default"]
    quad = Quadrotor(client, params, [0.0, 0.0, 10.0])
    u = quad.saturate([1e3, -1e3, 1e3, 1e3])
    np.testing.assert_allclose(
        u, [params.thrust_max, -params.torque_max[0], params.torque_max[1], params.torque_max[2]]
    )
    assert quad.saturate([-5.0, 0, 0, 0])[0] == params.thrust_min


def test_hover_thrust_holds_altitude(client):
    params = QUADROTOR_PRESETS["default"]
    quad = Quadrotor(client, params, [0.0, 0.0, 10.0])
    for _ in range(1000):
        quad.apply([params.mass * G, 0, 0, 0])
        pybullet.stepSimulation(physicsClientId=client)
    s = quad.state()
    assert abs(s.position[2] - 10.0) < 1e-6
    assert np.linalg.norm(s.linear_velocity) < 1e-6
