"""Leg kinematics of the 12-DOF biped: forward kinematics and the analytic IK.

The chain is the one in ``urts_common.robots.BipedParams`` (axes in
``LEG_JOINT_AXES``): at the hip centre yaw (z), roll (x) and pitch (y) axes
intersect, the knee pitches (y) ``thigh`` below, and at the ankle, ``shank``
below the knee, pitch (y) and roll (x) intersect. Because both triples
intersect, the leg IK is closed form (the decomposition of Kajita et al.,
"Introduction to Humanoid Robotics", sec. 2.5): the knee from the hip-ankle
distance, the ankle pitch and roll from that vector seen in the foot frame,
and the hip angles from the remaining rotation.

All functions broadcast over leading sample dimensions, so one call solves a
whole walking pattern (the IK benchmark times both forms).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from urts_common.robots import BIPED_JOINT_NAMES, BipedParams

#: Side sign: the left hip is at +y, the right at -y.
SIDES = {"left": 1.0, "right": -1.0}

#: Knee angle (rad) under which a leg counts as near the straight-knee
#: singularity, where the knee and ankle pitch rates blow up for a small
#: change in hip height.
STRAIGHT_KNEE_GUARD = 0.05


def _rotation(angle, i: int, j: int, sign: float):
    """Rotation about the axis not in (i, j); filled in place (np.stack is slow)."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    r = np.zeros(angle.shape + (3, 3))
    k = 3 - i - j
    r[..., k, k] = 1.0
    r[..., i, i] = c
    r[..., j, j] = c
    r[..., i, j] = -sign * s
    r[..., j, i] = sign * s
    return r


def rot_x(a):
    return _rotation(a, 1, 2, 1.0)


def rot_y(a):
    return _rotation(a, 0, 2, -1.0)


def rot_z(a):
    return _rotation(a, 0, 1, 1.0)


def _wrap(angle):
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def hip_offset(params: BipedParams, side: str) -> np.ndarray:
    """Hip centre in the pelvis frame."""
    return np.array([0.0, SIDES[side] * params.hip_width / 2.0, -params.hip_drop])


@dataclass(frozen=True)
class LegFrames:
    """World poses of the six child links of one leg, in joint order.

    ``positions[..., j, :]`` and ``rotations[..., j, :, :]`` are the frame of
    the link that joint j moves (hip-yaw link, hip-roll link, thigh, shank,
    ankle-pitch link, foot), located at joint j's axis.
    """

    positions: np.ndarray
    rotations: np.ndarray

    @property
    def ankle(self) -> np.ndarray:
        return self.positions[..., 5, :]

    @property
    def foot_rotation(self) -> np.ndarray:
        return self.rotations[..., 5, :, :]


def leg_fk(params: BipedParams, side: str, q, pelvis_pos=None, pelvis_rot=None) -> LegFrames:
    """Forward kinematics of one leg; ``q[..., 6]`` in LEG_JOINTS order."""
    q = np.asarray(q, dtype=float)
    batch = q.shape[:-1]
    p0 = np.zeros(batch + (3,)) if pelvis_pos is None else np.broadcast_to(pelvis_pos, batch + (3,))
    r0 = np.broadcast_to(np.eye(3), batch + (3, 3)) if pelvis_rot is None else np.broadcast_to(pelvis_rot, batch + (3, 3))
    hip = p0 + r0 @ hip_offset(params, side)
    r_yaw = r0 @ rot_z(q[..., 0])
    r_roll = r_yaw @ rot_x(q[..., 1])
    r_thigh = r_roll @ rot_y(q[..., 2])
    knee = hip + r_thigh @ np.array([0.0, 0.0, -params.thigh])
    r_shank = r_thigh @ rot_y(q[..., 3])
    ankle = knee + r_shank @ np.array([0.0, 0.0, -params.shank])
    r_ankle_pitch = r_shank @ rot_y(q[..., 4])
    r_foot = r_ankle_pitch @ rot_x(q[..., 5])
    positions = np.stack([hip, hip, hip, knee, ankle, ankle], axis=-2)
    rotations = np.stack([r_yaw, r_roll, r_thigh, r_shank, r_ankle_pitch, r_foot], axis=-3)
    return LegFrames(positions, rotations)


def leg_ik(params: BipedParams, side: str, pelvis_pos, pelvis_rot, ankle_pos, foot_rot):
    """Analytic IK of one leg: pelvis and ankle poses to the six joint angles.

    Returns ``(q[..., 6], reachable[...])``. Where the hip-ankle distance
    exceeds the straight leg (thigh + shank) the distance is clamped, the knee
    comes out straight and ``reachable`` is False: the caller is told, the
    numbers are not silently bent.
    """
    a, b = params.thigh, params.shank
    hip = np.asarray(pelvis_pos, float) + np.asarray(pelvis_rot, float) @ hip_offset(params, side)
    foot_rot = np.asarray(foot_rot, float)
    # Hip centre seen from the ankle, in the foot frame.
    r = np.einsum("...ji,...j->...i", foot_rot, hip - np.asarray(ankle_pos, float))
    dist = np.linalg.norm(r, axis=-1)
    reach = a + b
    reachable = dist <= reach * (1.0 + 1e-12)
    dist_c = np.minimum(dist, reach)
    cos_knee = np.clip((dist_c**2 - a**2 - b**2) / (2.0 * a * b), -1.0, 1.0)
    knee = np.arccos(cos_knee)
    # The ankle-hip vector lies in the ankle-pitch link's xz plane; the roll
    # that puts it there is taken within +-90 deg (the joint's range), which
    # fixes the sign of its z component there.
    ankle_roll = np.arctan2(r[..., 1], r[..., 2])
    ankle_roll = np.where(ankle_roll > np.pi / 2, ankle_roll - np.pi, ankle_roll)
    ankle_roll = np.where(ankle_roll < -np.pi / 2, ankle_roll + np.pi, ankle_roll)
    in_plane_z = np.where(r[..., 2] * np.cos(ankle_roll) >= 0.0, 1.0, -1.0) * np.hypot(r[..., 1], r[..., 2])
    # Direction of the hip from the ankle in the shank frame, minus the same
    # direction in the ankle-pitch frame, is the ankle pitch.
    shank_angle = np.arctan2(-a * np.sin(knee), b + a * np.cos(knee))
    ankle_pitch = _wrap(shank_angle - np.arctan2(r[..., 0], in_plane_z))
    # Remaining hip rotation Rz(q1) Rx(q2) Ry(q3).
    rest = (
        np.swapaxes(np.asarray(pelvis_rot, float), -1, -2)
        @ foot_rot
        @ np.swapaxes(rot_x(ankle_roll), -1, -2)
        @ np.swapaxes(rot_y(knee + ankle_pitch), -1, -2)
    )
    hip_yaw = np.arctan2(-rest[..., 0, 1], rest[..., 1, 1])
    hip_roll = np.arctan2(
        rest[..., 2, 1], -rest[..., 0, 1] * np.sin(hip_yaw) + rest[..., 1, 1] * np.cos(hip_yaw)
    )
    hip_pitch = np.arctan2(-rest[..., 2, 0], rest[..., 2, 2])
    q = np.stack([hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll], axis=-1)
    return q, reachable


@dataclass(frozen=True)
class IKSolution:
    """Joint angles of both legs plus what went wrong, sample by sample.

    ``q[..., 12]`` is in BIPED_JOINT_NAMES order. ``outside_limits[..., 12]``
    marks joints beyond the URDF limits (left as computed, not clipped),
    ``unreachable[..., 2]`` legs whose target was out of reach (knee forced
    straight), ``near_straight_knee[..., 2]`` legs inside STRAIGHT_KNEE_GUARD.
    """

    q: np.ndarray
    outside_limits: np.ndarray
    unreachable: np.ndarray
    near_straight_knee: np.ndarray

    @property
    def ok(self) -> bool:
        return not (self.outside_limits.any() or self.unreachable.any())

    def problems(self) -> list:
        """Human-readable list of the joints and legs in trouble (first sample each)."""
        out = []
        for j in np.unique(np.nonzero(self.outside_limits)[-1]):
            out.append(f"{BIPED_JOINT_NAMES[j]} outside its limits")
        for leg, name in enumerate(("left", "right")):
            if self.unreachable[..., leg].any():
                out.append(f"{name} ankle target out of reach")
        return out


def joint_limits(params: BipedParams):
    """(lower, upper) arrays of shape (12,) in BIPED_JOINT_NAMES order."""
    lower = np.array(params.joint_lower * 2)
    upper = np.array(params.joint_upper * 2)
    return lower, upper


def biped_ik(params: BipedParams, pelvis_pos, pelvis_rot, left_ankle, left_rot, right_ankle, right_rot) -> IKSolution:
    """Both legs: pelvis pose and the two ankle poses to the 12 joint angles."""
    ql, ok_l = leg_ik(params, "left", pelvis_pos, pelvis_rot, left_ankle, left_rot)
    qr, ok_r = leg_ik(params, "right", pelvis_pos, pelvis_rot, right_ankle, right_rot)
    q = np.concatenate([ql, qr], axis=-1)
    lower, upper = joint_limits(params)
    tol = 1e-9
    outside = (q < lower - tol) | (q > upper + tol)
    knees = np.stack([ql[..., 3], qr[..., 3]], axis=-1)
    return IKSolution(
        q=q,
        outside_limits=outside,
        unreachable=~np.stack([ok_l, ok_r], axis=-1),
        near_straight_knee=knees < STRAIGHT_KNEE_GUARD,
    )
