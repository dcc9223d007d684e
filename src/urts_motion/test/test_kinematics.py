import numpy as np
import pybullet as pb
import pytest

from urts_common.frames import rotation_from_euler
from urts_common.robots import BIPED_JOINT_NAMES, BipedParams
from urts_common.urdf import biped_urdf_file
from urts_motion.core.kinematics import biped_ik, joint_limits, leg_fk, leg_ik, rot_z
from urts_motion.core.mass_model import MassModel, PostureModel, com_of_links, link_positions, posture

ROBOT = BipedParams()


def _workspace_samples(n, seed=0):
    """Joint vectors across the limits, minus 10 deg at the singular edges:
    hip roll +-90 deg (gimbal lock of the yaw-roll-pitch hip), knee 0
    (straight leg), ankle pitch +-90 deg (ankle folded onto the shank), and
    ankle roll +-90 deg (the hip-ankle line lies in the sole plane, so the
    roll branch is ambiguous there)."""
    rng = np.random.default_rng(seed)
    lower, upper = joint_limits(ROBOT)
    lower, upper = lower[:6].copy(), upper[:6].copy()
    margin = np.radians(10)
    lower[1], upper[1] = lower[1] + margin, upper[1] - margin
    lower[3] = margin
    lower[4], upper[4] = lower[4] + margin, upper[4] - margin
    lower[5], upper[5] = lower[5] + margin, upper[5] - margin
    return rng.uniform(lower, upper, size=(n, 6))


@pytest.mark.parametrize("side", ["left", "right"])
def test_ik_inverts_fk_across_the_workspace(side):
    q = _workspace_samples(20000, seed=1 if side == "left" else 2)
    pelvis_pos = np.array([0.1, -0.2, 0.3])
    pelvis_rot = rot_z(0.7)
    frames = leg_fk(ROBOT, side, q, pelvis_pos, pelvis_rot)
    q_ik, reachable = leg_ik(ROBOT, side, pelvis_pos, pelvis_rot, frames.ankle, frames.foot_rotation)
    assert reachable.all()
    assert np.abs(q_ik - q).max() < 1e-6


def test_limits_are_reported_not_clipped():
    q = np.zeros((2, 12))
    q[:, 3] = q[:, 9] = 0.5
    q[1, 0] = 1.3  # left hip yaw beyond +60 deg
    fl = leg_fk(ROBOT, "left", q[:, :6])
    fr = leg_fk(ROBOT, "right", q[:, 6:])
    sol = biped_ik(ROBOT, np.zeros(3), np.eye(3), fl.ankle, fl.foot_rotation, fr.ankle, fr.foot_rotation)
    assert np.allclose(sol.q, q, atol=1e-9)  # the value beyond the limit comes back as it is
    assert not sol.outside_limits[0].any()
    assert sol.outside_limits[1].tolist() == [j == 0 for j in range(12)]
    assert sol.problems() == [f"{BIPED_JOINT_NAMES[0]} outside its limits"]


def test_unreachable_target_is_flagged_and_knee_guard_reported():
    foot = np.array([0.0, ROBOT.hip_width / 2, -ROBOT.hip_drop - ROBOT.thigh - ROBOT.shank - 0.02])
    right = np.array([0.0, -ROBOT.hip_width / 2, -ROBOT.hip_drop - 0.2])
    sol = biped_ik(ROBOT, np.zeros(3), np.eye(3), foot, np.eye(3), right, np.eye(3))
    assert sol.unreachable.tolist() == [True, False]
    assert sol.near_straight_knee.tolist() == [True, False]
    assert np.isfinite(sol.q).all()
    assert not sol.ok


def test_fk_matches_pybullet_link_frames():
    client = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(
            biped_urdf_file(ROBOT),
            [0.2, -0.1, 0.5],
            pb.getQuaternionFromEuler([0, 0, 0.4]),
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )
        q = _workspace_samples(5, seed=3)
        for row in q:
            for j, value in enumerate(np.concatenate([row, row[::-1] * 0.5])):
                pb.resetJointState(body, j, float(value), physicsClientId=client)
            full = np.concatenate([row, row[::-1] * 0.5])
            for side, sl, offset in (("left", slice(0, 6), 0), ("right", slice(6, 12), 6)):
                frames = leg_fk(ROBOT, side, full[sl], np.array([0.2, -0.1, 0.5]), rot_z(0.4))
                for j in range(6):
                    state = pb.getLinkState(body, offset + j, computeForwardKinematics=True, physicsClientId=client)
                    rot = np.array(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
                    assert np.allclose(state[4], frames.positions[j], atol=1e-6)
                    assert np.allclose(rot, frames.rotations[j], atol=1e-6)
    finally:
        pb.disconnect(client)


def test_single_sample_ik_matches_the_batched_form():
    """biped_ik on one sample runs the formulas on floats: same answers and flags as the batch."""
    q = np.concatenate([_workspace_samples(300, seed=5), _workspace_samples(300, seed=6)], axis=1)
    q[::7, 0] = 1.3  # some hip yaws beyond their limit
    pelvis_pos, pelvis_rot = np.array([0.3, 0.1, 0.4]), rot_z(-0.5)
    fl = leg_fk(ROBOT, "left", q[:, :6], pelvis_pos, pelvis_rot)
    fr = leg_fk(ROBOT, "right", q[:, 6:], pelvis_pos, pelvis_rot)
    fl.ankle[::11] += [0.0, 0.0, -0.3]  # and some out of reach
    batch = biped_ik(ROBOT, pelvis_pos, pelvis_rot, fl.ankle, fl.foot_rotation, fr.ankle, fr.foot_rotation)
    assert batch.outside_limits.any() and batch.unreachable.any()
    for i in range(len(q)):
        one = biped_ik(
            ROBOT, pelvis_pos, pelvis_rot, fl.ankle[i], fl.foot_rotation[i], fr.ankle[i], fr.foot_rotation[i]
        )
        assert np.allclose(one.q, batch.q[i], atol=1e-12)
        for flag in ("outside_limits", "unreachable", "near_straight_knee"):
            assert (getattr(one, flag) == getattr(batch, flag)[i]).all(), flag


def test_link_coms_match_pybullet():
    """mass_model's link CoMs (and so the whole-body CoM the pelvis solve
    matches) against pybullet's on the URDF the simulator loads."""
    model = MassModel.from_params(ROBOT)
    client = pb.connect(pb.DIRECT)
    try:
        pos, yaw = np.array([0.2, -0.1, 0.5]), 0.4
        body = pb.loadURDF(
            biped_urdf_file(ROBOT),
            pos,
            pb.getQuaternionFromEuler([0, 0, yaw]),
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )
        q = np.concatenate([_workspace_samples(5, seed=7), _workspace_samples(5, seed=8)], axis=1)
        links = link_positions(model, pos, rot_z(yaw), q)
        base_com = np.array(pb.getBasePositionAndOrientation(body, physicsClientId=client)[0])
        for k, row in enumerate(q):
            for j, value in enumerate(row):
                pb.resetJointState(body, j, float(value), physicsClientId=client)
            leg_coms = [
                pb.getLinkState(body, j, computeForwardKinematics=True, physicsClientId=client)[0] for j in range(12)
            ]
            assert np.allclose(links[k, -12:], leg_coms, atol=1e-9)
            masses = [
                pb.getDynamicsInfo(body, j, physicsClientId=client)[0]
                for j in range(-1, pb.getNumJoints(body, physicsClientId=client))
            ]
            coms = [base_com] + [
                pb.getLinkState(body, j, computeForwardKinematics=True, physicsClientId=client)[0]
                for j in range(pb.getNumJoints(body, physicsClientId=client))
            ]
            whole = np.average(coms, axis=0, weights=masses)
            assert np.allclose(com_of_links(model, links[k]), whole, atol=1e-9)
    finally:
        pb.disconnect(client)


def test_single_posture_matches_the_batched_com_and_fk():
    """mass_model.posture (one posture on floats, the stabilizer's) against the batched link_positions CoM and
    leg_fk, for postures across the workspace and pelvis tilts up to 30 deg."""
    model = MassModel.from_params(ROBOT)
    fast = PostureModel.from_mass_model(model)
    q = np.concatenate([_workspace_samples(2000, seed=9), _workspace_samples(2000, seed=10)], axis=1)
    tilts = np.random.default_rng(11).uniform(-0.5, 0.5, size=(len(q), 2))
    rot = np.array([rotation_from_euler(roll, pitch, 0.0) for roll, pitch in tilts])
    origin = np.zeros((len(q), 3))
    com = com_of_links(model, link_positions(model, origin, rot, q))
    frames = {
        "left": leg_fk(ROBOT, "left", q[:, :6], origin, rot),
        "right": leg_fk(ROBOT, "right", q[:, 6:], origin, rot),
    }
    for i, (roll, pitch) in enumerate(tilts):
        one_com, ankles, feet = posture(fast, q[i].tolist(), roll, pitch)
        np.testing.assert_allclose(one_com, com[i], rtol=0.0, atol=1e-12)
        for side, f in frames.items():
            np.testing.assert_allclose(ankles[side], f.ankle[i], rtol=0.0, atol=1e-12)
            np.testing.assert_allclose(feet[side], f.foot_rotation[i], rtol=0.0, atol=1e-12)
