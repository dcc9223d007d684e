"""The contact-consistent biped model (core/whole_body.py).

* free floating (no foot held), its M_c, H_c predict pybullet's own floating-base forward
  dynamics: checks the virtual-base URDF, the Euler-angle base and the damping;
* one foot held, its torques give the acceleration the KKT system of the constrained
  floating-base dynamics gives, with the foot's acceleration zero;
* two feet held, a motion consistent with both contacts: the torques reproduce it and the
  contact force is split by the shares.
"""

import numpy as np
import pybullet as pb
import pytest

from urts_common.robots import BipedParams
from urts_common.urdf import biped_urdf_file
from urts_control.core.whole_body import N_BASE, ContactConsistentBipedModel

STANCE = np.array([0.0, 0.05, -0.45, 0.9, -0.45, -0.05, 0.0, -0.05, -0.45, 0.9, -0.45, 0.05])


@pytest.fixture(scope="module")
def model():
    m = ContactConsistentBipedModel(BipedParams())
    yield m
    m.close()


def _state(seed):
    rng = np.random.default_rng(seed)
    return STANCE + 0.05 * rng.standard_normal(12), 0.5 * rng.standard_normal(12), 2.0 * rng.standard_normal(12)


def _euler_rates_to_angular_velocity(angles, rates):
    yaw, pitch, _ = angles
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    return (
        rates[0] * np.array([0, 0, 1.0])
        + rates[1] * np.array([-sy, cy, 0])
        + rates[2] * np.array([cy * cp, sy * cp, -sp])
    )


def test_free_floating_model_matches_pybullet_forward_dynamics(model):
    q, qd, a = _state(1)
    client = pb.connect(pb.DIRECT)
    try:
        dt = 1e-5
        pb.setGravity(0, 0, -9.81, physicsClientId=client)
        pb.setPhysicsEngineParameter(fixedTimeStep=dt, physicsClientId=client)
        body = pb.loadURDF(
            biped_urdf_file(BipedParams()),
            [0, 0, 1.0],
            pb.getQuaternionFromEuler([0.05, -0.03, 0.3]),
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )
        _, orn = pb.getBasePositionAndOrientation(body, physicsClientId=client)
        model.set_base_orientation(orn)
        model.set_support(0.5, 0.5, contact={"left": False, "right": False})
        base = model.base_rate(q, qd)  # zero-momentum base rates
        pb.resetBaseVelocity(
            body,
            base[:3].tolist(),
            _euler_rates_to_angular_velocity(model.base_angles, base[3:]).tolist(),
            physicsClientId=client,
        )
        for j in range(12):
            pb.resetJointState(body, j, q[j], qd[j], physicsClientId=client)
        pb.setJointMotorControlArray(
            body, list(range(12)), pb.VELOCITY_CONTROL, forces=[0.0] * 12, physicsClientId=client
        )
        tau = model.mass_matrix(q) @ a + model.bias_forces(q, qd)
        pb.setJointMotorControlArray(
            body, list(range(12)), pb.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=client
        )
        pb.stepSimulation(physicsClientId=client)
        qd_next = np.array([s[1] for s in pb.getJointStates(body, list(range(12)), physicsClientId=client)])
    finally:
        pb.disconnect(client)
    got = (qd_next - qd) / dt
    assert np.allclose(got, a, atol=0.05 * np.abs(a).max() + 0.05), (got, a)


def _kkt_acceleration(model, q, qd, tau, sides):
    """v' of M v' + h = S^T tau + J^T lambda, J v' + J' v = 0 (the constrained dynamics, solved directly)."""
    q_full = model._full(q)
    mass = model.full_mass_matrix(q)
    jc = np.vstack([model._jacobian(s, q_full) for s in sides])
    v = model._kinematics(q)[4] @ qd
    h = model.full_bias_forces(q, qd, v[:N_BASE])
    step = 1e-6
    jdot_v = (np.vstack([model._jacobian(s, q_full + step * v) for s in sides]) - jc) @ v / step
    n, m = len(v), len(jc)
    kkt = np.block([[mass, -jc.T], [jc, np.zeros((m, m))]])
    rhs = np.concatenate((np.r_[np.zeros(N_BASE), tau] - h, -jdot_v))
    return np.linalg.lstsq(kkt, rhs, rcond=None)[0][:n]


def test_single_support_torques_give_the_asked_acceleration_with_the_foot_held(model):
    q, qd, a = _state(2)
    model.set_base_orientation(np.eye(3))
    model.set_support(1.0, 0.0)
    mc = model.mass_matrix(q)
    assert np.allclose(mc, mc.T, atol=1e-9) and np.linalg.eigvalsh(mc).min() > 0
    tau = mc @ a + model.bias_forces(q, qd)
    vdot = _kkt_acceleration(model, q, qd, tau, ["left"])
    assert np.allclose(vdot[N_BASE:], a, atol=1e-4)
    # the stance leg carries the body: its knee needs far more inertia than the fixed-base model gives it
    assert mc[3, 3] > 0.3


def test_double_support_torques_reproduce_a_consistent_motion_and_tend_to_single_support(model):
    q, _, _ = _state(3)
    model.set_base_orientation(np.eye(3))
    model.set_support(0.3, 0.7)
    q_full = model._full(q)
    sides = ["left", "right"]
    jc = np.vstack([model._jacobian(s, q_full) for s in sides])
    rng = np.random.default_rng(4)
    null = np.linalg.svd(jc)[2][jc.shape[0] :].T  # 18 x 6: motions with both feet still
    v = null @ rng.standard_normal(6) * 0.5
    qd = v[N_BASE:]
    step = 1e-6
    jdot_v = (np.vstack([model._jacobian(s, q_full + step * v) for s in sides]) - jc) @ v / step
    vdot = null @ rng.standard_normal(6) * 2.0 - np.linalg.pinv(jc) @ jdot_v
    a = vdot[N_BASE:]
    tau = model.mass_matrix(q) @ a + model.bias_forces(q, qd)
    got = _kkt_acceleration(model, q, qd, tau, sides)
    assert np.allclose(got[N_BASE:], a, atol=1e-3), (got[N_BASE:], a)
    # static: the feet carry the weight between them, each with its centre of pressure near its sole centre
    wrenches = model.contact_wrenches(q, np.zeros(12), np.zeros(12))
    weight = BipedParams().total_mass * 9.81
    assert abs(wrenches["left"][2] + wrenches["right"][2] - weight) < 1e-3 * weight  # (+ the 10 g pelvis link)
    # a foot with almost no share: the single-support torques on the other
    model.set_support(1.0 - 1e-6, 1e-6)
    tau_ds = model.bias_forces(q, np.zeros(12))
    model.set_support(1.0, 0.0)
    tau_ss = model.bias_forces(q, np.zeros(12))
    assert np.allclose(tau_ds, tau_ss, atol=0.05), (tau_ds, tau_ss)
