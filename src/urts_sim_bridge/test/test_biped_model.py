"""The pybullet biped: 12 torque-controlled joints as documented, ~23 kg, stands under PD."""

import math

import numpy as np
import pybullet
import pytest

from urts_common.robots import BIPED_JOINT_NAMES, GRAVITY, LEG_JOINT_AXES, BipedParams
from urts_common.urdf import PELVIS_MASS
from urts_sim_bridge.core.biped import Biped, crouch_pose, standing_height

DT = 1e-3


def make_client(solver_iterations: int = 50) -> int:
    c = pybullet.connect(pybullet.DIRECT)
    pybullet.setGravity(0, 0, -GRAVITY, physicsClientId=c)
    pybullet.setPhysicsEngineParameter(fixedTimeStep=DT, numSolverIterations=solver_iterations, physicsClientId=c)
    ground = pybullet.createMultiBody(
        0, pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=c), physicsClientId=c
    )
    pybullet.changeDynamics(ground, -1, lateralFriction=1.0, physicsClientId=c)
    return c


@pytest.fixture(params=[50])
def client(request):
    c = make_client(request.param)
    yield c
    pybullet.disconnect(c)


def test_twelve_actuated_joints_with_documented_limits(client):
    params = BipedParams()
    robot = Biped(client, params, (0.0, 0.0))
    revolute = []
    for j in range(pybullet.getNumJoints(robot.body, physicsClientId=client)):
        info = pybullet.getJointInfo(robot.body, j, physicsClientId=client)
        if info[2] == pybullet.JOINT_REVOLUTE:
            revolute.append(info)
    assert [info[1].decode() for info in revolute] == list(BIPED_JOINT_NAMES)
    for k, info in enumerate(revolute):
        leg = k % 6
        assert info[8] == pytest.approx(params.joint_lower[leg], abs=1e-5)
        assert info[9] == pytest.approx(params.joint_upper[leg], abs=1e-5)
        assert info[10] == pytest.approx(params.joint_effort[leg])
        assert info[13] == pytest.approx(LEG_JOINT_AXES[leg])
    # Knee 0..160 deg, hip yaw +-60 deg (reference-models.md).
    knee = revolute[3]
    assert math.degrees(knee[8]) == pytest.approx(0.0) and math.degrees(knee[9]) == pytest.approx(160.0, abs=0.01)
    assert math.degrees(revolute[0][9]) == pytest.approx(60.0, abs=0.01)


def test_total_mass_about_23_kg(client):
    robot = Biped(client, BipedParams(), (0.0, 0.0))
    assert robot.mass == pytest.approx(23.0, abs=0.1)
    assert robot.mass == pytest.approx(BipedParams().total_mass + PELVIS_MASS, rel=1e-9)


def test_default_velocity_motors_are_off(client):
    """With zero torque and no motors, a leg lifted off the ground swings freely under gravity."""
    robot = Biped(client, BipedParams(), (0.0, 0.0))
    pybullet.resetBasePositionAndOrientation(robot.body, [0, 0, 2.0], [0, 0, 0, 1], physicsClientId=client)
    pybullet.createConstraint(
        robot.body, -1, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0, 0, 2.0], physicsClientId=client
    )
    q_start, _ = robot.joints()
    for _ in range(300):
        robot.apply(np.zeros(12))
        pybullet.stepSimulation(physicsClientId=client)
    q_end, _ = robot.joints()
    assert np.abs(q_end - q_start).max() > 0.2  # crouched knees straighten / fold: nothing holds them


def test_torque_saturates_at_effort(client):
    params = BipedParams()
    robot = Biped(client, params, (0.0, 0.0))
    np.testing.assert_allclose(robot.saturate(np.full(12, 1e4)), np.array(params.joint_effort * 2))


@pytest.mark.parametrize("client", [50, 20], indirect=True, ids=["50_iterations", "20_iterations"])
def test_stands_five_seconds_under_joint_pd(client):
    """PD hold of the spawn crouch at a 5 ms control period (zero-order hold, 1 kHz physics).

    Also at 20 solver iterations: the contact stays stable with the cheaper setting.
    """
    params = BipedParams()
    robot = Biped(client, params, (0.0, 0.0))
    target = crouch_pose(Biped.SPAWN_KNEE_BEND)
    start_height = robot.state().position[2]
    kp, kd, period = 100.0, 1.0, 5
    torques = np.zeros(12)
    for k in range(5000):
        if k % period == 0:
            q, dq = robot.joints()
            torques = kp * (target - q) - kd * dq
        robot.apply(torques)
        pybullet.stepSimulation(physicsClientId=client)
    s = robot.state()
    assert start_height == pytest.approx(standing_height(params, Biped.SPAWN_KNEE_BEND), abs=2e-3)
    assert abs(s.position[2] - start_height) < 0.02  # m: no collapse
    assert math.degrees(s.tilt) < 5.0
    assert np.linalg.norm(s.position[:2]) < 0.03  # m: no drift or slip

    contact = robot.contact()
    total = contact.left_normal_force + contact.right_normal_force
    assert contact.left_contact and contact.right_contact
    assert total == pytest.approx(robot.mass * GRAVITY, rel=0.05)
    # Measured ZMP (centre of pressure) lies inside the support polygon, at ground level.
    assert contact.zmp_valid and abs(contact.zmp[2]) < 1e-3
    half_width = 0.5 * params.hip_width + 0.5 * params.foot_width
    assert abs(contact.zmp[1]) < half_width
    assert (
        -0.5 * params.foot_length + params.foot_x_offset
        < contact.zmp[0]
        < 0.5 * params.foot_length + params.foot_x_offset
    )


def test_unpowered_biped_falls(client):
    """Zero torque: nothing fakes a stance (the sim does not hold the robot up)."""
    robot = Biped(client, BipedParams(), (0.0, 0.0))
    start = robot.state().position[2]
    for _ in range(1500):
        robot.apply(np.zeros(12))
        pybullet.stepSimulation(physicsClientId=client)
    assert robot.state().position[2] < start - 0.1


def test_contact_reports_no_zmp_in_the_air(client):
    robot = Biped(client, BipedParams(), (0.0, 0.0))
    pybullet.resetBasePositionAndOrientation(robot.body, [0, 0, 1.0], [0, 0, 0, 1], physicsClientId=client)
    pybullet.stepSimulation(physicsClientId=client)
    contact = robot.contact()
    assert not contact.zmp_valid and not contact.left_contact and not contact.right_contact
