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
whole walking pattern; ``biped_ik`` on a single sample runs the same IK
formulas on Python floats instead (the IK benchmark times both forms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from urts_common.robots import BIPED_JOINT_NAMES, BipedParams

#: Side sign: the left hip is at +y, the right at -y.
SIDES = {"left": 1.0, "right": -1.0}

#: Knee angle (rad) under which a leg counts as near the straight-knee
#: singularity, where the knee and ankle pitch rates blow up for a small
#: change in hip height.
STRAIGHT_KNEE_GUARD = 0.05

#: A joint counts as outside its limits only beyond this (rad): round-off at a limit is not a violation.
LIMIT_TOLERANCE = 1e-9


def rot_z(angle):
    """Rotations about z, (..., 3, 3); filled in place (np.stack is slow)."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    r = np.zeros(angle.shape + (3, 3))
    r[..., 2, 2] = 1.0
    r[..., 0, 0] = c
    r[..., 1, 1] = c
    r[..., 0, 1] = -s
    r[..., 1, 0] = s
    return r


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


def _post_rotate(rot, c, s, axis: int):
    """``rot @ R_axis(angle)`` from its columns (an elementary rotation mixes two of them).

    Batched 3x3 products are the cost of the FK; two scaled column sums are
    several times cheaper than np.matmul on stacks of tiny matrices.
    """
    i, j = {0: (1, 2), 1: (2, 0), 2: (0, 1)}[axis]
    out = np.empty(rot.shape)
    ci, cj = rot[..., :, i], rot[..., :, j]
    c, s = c[..., None], s[..., None]
    out[..., :, axis] = rot[..., :, axis]
    out[..., :, i] = c * ci + s * cj
    out[..., :, j] = c * cj - s * ci
    return out


def leg_fk(params: BipedParams, side: str, q, pelvis_pos=None, pelvis_rot=None) -> LegFrames:
    """Forward kinematics of one leg; ``q[..., 6]`` in LEG_JOINTS order."""
    q = np.asarray(q, dtype=float)
    batch = q.shape[:-1]
    p0 = np.zeros(batch + (3,)) if pelvis_pos is None else np.broadcast_to(pelvis_pos, batch + (3,))
    r0 = (
        np.broadcast_to(np.eye(3), batch + (3, 3))
        if pelvis_rot is None
        else np.broadcast_to(pelvis_rot, batch + (3, 3))
    )
    offset = hip_offset(params, side)
    hip = p0 + r0[..., :, 1] * offset[1] + r0[..., :, 2] * offset[2]
    # The three pitch joints share the y axis: thigh, shank and ankle-pitch
    # link are the roll link turned by the running sums of their angles.
    angles = np.concatenate([q[..., :2], np.cumsum(q[..., 2:5], axis=-1), q[..., 5:]], axis=-1)
    c, s = np.cos(angles), np.sin(angles)
    rotations = np.empty(batch + (6, 3, 3))
    rotations[..., 0, :, :] = _post_rotate(r0, c[..., 0], s[..., 0], 2)
    rotations[..., 1, :, :] = _post_rotate(rotations[..., 0, :, :], c[..., 1], s[..., 1], 0)
    for j in (2, 3, 4):
        rotations[..., j, :, :] = _post_rotate(rotations[..., 1, :, :], c[..., j], s[..., j], 1)
    rotations[..., 5, :, :] = _post_rotate(rotations[..., 4, :, :], c[..., 5], s[..., 5], 0)
    knee = hip - params.thigh * rotations[..., 2, :, 2]
    ankle = knee - params.shank * rotations[..., 3, :, 2]
    positions = np.stack([hip, hip, hip, knee, ankle, ankle], axis=-2)
    return LegFrames(positions, rotations)


class _Vectorised:
    """Element-wise maths over numpy arrays (a whole pattern per call)."""

    sqrt, atan2, acos, cos, sin, hypot = np.sqrt, np.arctan2, np.arccos, np.cos, np.sin, np.hypot
    minimum, select = np.minimum, np.where

    @staticmethod
    def clip(x, lo, hi):
        return np.clip(x, lo, hi)


class _Scalar:
    """The same operations on Python floats (math module): one sample per call.

    numpy's per-call overhead (~1 us an operation) makes a single-sample IK
    through numpy 5-10 times slower than these.
    """

    sqrt, atan2, acos, cos, sin, hypot = math.sqrt, math.atan2, math.acos, math.cos, math.sin, math.hypot
    minimum = min

    @staticmethod
    def select(cond, a, b):
        return a if cond else b

    @staticmethod
    def clip(x, lo, hi):
        return min(max(x, lo), hi)


def _leg_ik_terms(xp, params: BipedParams, side: str, p, rot, ankle, foot):
    """The analytic leg IK on components: ``p``, ``ankle`` 3-sequences and
    ``rot``, ``foot`` 3x3 nested sequences (``rot[i][j]``) of floats or arrays,
    evaluated with backend ``xp`` (_Scalar or _Vectorised).

    Returns the six joint angles and the reachability flag.
    """
    a, b = params.thigh, params.shank
    _, hip_y, hip_z = hip_offset(params, side)
    # Hip centre seen from the ankle, in the foot frame: r = F^T (hip - ankle).
    d = [p[i] + rot[i][1] * hip_y + rot[i][2] * hip_z - ankle[i] for i in range(3)]
    r0, r1, r2 = (foot[0][j] * d[0] + foot[1][j] * d[1] + foot[2][j] * d[2] for j in range(3))
    dist = xp.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    reach = a + b
    reachable = dist <= reach * (1.0 + 1e-12)
    dist_c = xp.minimum(dist, reach)
    knee = xp.acos(xp.clip((dist_c * dist_c - a * a - b * b) / (2.0 * a * b), -1.0, 1.0))
    # The ankle-hip vector lies in the ankle-pitch link's xz plane; the roll
    # that puts it there is taken within +-90 deg (the joint's range), which
    # fixes the sign of its z component there.
    roll = xp.atan2(r1, r2)
    roll = xp.select(roll > math.pi / 2, roll - math.pi, roll)
    roll = xp.select(roll < -math.pi / 2, roll + math.pi, roll)
    cr, sr = xp.cos(roll), xp.sin(roll)
    in_plane_z = xp.select(r2 * cr >= 0.0, 1.0, -1.0) * xp.hypot(r1, r2)
    # Direction of the hip from the ankle in the shank frame, minus the same
    # direction in the ankle-pitch frame, is the ankle pitch.
    shank_angle = xp.atan2(-a * xp.sin(knee), b + a * xp.cos(knee))
    pitch = _wrap(shank_angle - xp.atan2(r0, in_plane_z))
    # Remaining hip rotation Rz(q1) Rx(q2) Ry(q3) = R^T F Rx(roll)^T Ry(knee + pitch)^T:
    # only five of its entries are needed.
    m = [[rot[0][i] * foot[0][j] + rot[1][i] * foot[1][j] + rot[2][i] * foot[2][j] for j in range(3)] for i in range(3)]
    n01 = cr * m[0][1] - sr * m[0][2]
    n11 = cr * m[1][1] - sr * m[1][2]
    n21 = cr * m[2][1] - sr * m[2][2]
    n22 = sr * m[2][1] + cr * m[2][2]
    ck, sk = xp.cos(knee + pitch), xp.sin(knee + pitch)
    rest20 = ck * m[2][0] + sk * n22
    rest22 = ck * n22 - sk * m[2][0]
    hip_yaw = xp.atan2(-n01, n11)
    hip_roll = xp.atan2(n21, -n01 * xp.sin(hip_yaw) + n11 * xp.cos(hip_yaw))
    hip_pitch = xp.atan2(-rest20, rest22)
    return (hip_yaw, hip_roll, hip_pitch, knee, pitch, roll), reachable


def _components(x, shape):
    """``x[..., i]`` (vectors) or ``x[..., i, j]`` (matrices) as nested lists of arrays."""
    x = np.asarray(x, float)
    if len(shape) == 1:
        return [x[..., i] for i in range(3)]
    return [[x[..., i, j] for j in range(3)] for i in range(3)]


def leg_ik(params: BipedParams, side: str, pelvis_pos, pelvis_rot, ankle_pos, foot_rot):
    """Analytic IK of one leg: pelvis and ankle poses to the six joint angles.

    Returns ``(q[..., 6], reachable[...])``. Where the hip-ankle distance
    exceeds the straight leg (thigh + shank) the distance is clamped, the knee
    comes out straight and ``reachable`` is False: the caller is told, the
    numbers are not silently bent.
    """
    terms, reachable = _leg_ik_terms(
        _Vectorised,
        params,
        side,
        _components(pelvis_pos, (3,)),
        _components(pelvis_rot, (3, 3)),
        _components(ankle_pos, (3,)),
        _components(foot_rot, (3, 3)),
    )
    q = np.stack(np.broadcast_arrays(*terms), axis=-1)
    return q, np.broadcast_to(reachable, q.shape[:-1])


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
    """Both legs: pelvis pose and the two ankle poses to the 12 joint angles.

    Batched inputs (leading sample dimensions) go through numpy; a single
    sample (3-vectors and 3x3 matrices) goes through the same formulas on
    Python floats, which is what a per-sample caller needs (see _Scalar).
    """
    inputs = [np.asarray(x, float) for x in (pelvis_pos, pelvis_rot, left_ankle, left_rot, right_ankle, right_rot)]
    if [x.ndim for x in inputs] == [1, 2, 1, 2, 1, 2]:
        return _biped_ik_single(params, *(x.tolist() for x in inputs))
    pelvis_pos, pelvis_rot, left_ankle, left_rot, right_ankle, right_rot = inputs
    ql, ok_l = leg_ik(params, "left", pelvis_pos, pelvis_rot, left_ankle, left_rot)
    qr, ok_r = leg_ik(params, "right", pelvis_pos, pelvis_rot, right_ankle, right_rot)
    q = np.concatenate(np.broadcast_arrays(ql, qr), axis=-1)
    lower, upper = joint_limits(params)
    outside = (q < lower - LIMIT_TOLERANCE) | (q > upper + LIMIT_TOLERANCE)
    knees = np.stack([q[..., 3], q[..., 9]], axis=-1)
    return IKSolution(
        q=q,
        outside_limits=outside,
        unreachable=~np.stack(np.broadcast_arrays(ok_l, ok_r), axis=-1),
        near_straight_knee=knees < STRAIGHT_KNEE_GUARD,
    )


def _biped_ik_single(
    params: BipedParams, pelvis_pos, pelvis_rot, left_ankle, left_rot, right_ankle, right_rot
) -> IKSolution:
    """biped_ik for one sample, on Python floats (lists in, arrays of the batched shapes out)."""
    ql, ok_l = _leg_ik_terms(_Scalar, params, "left", pelvis_pos, pelvis_rot, left_ankle, left_rot)
    qr, ok_r = _leg_ik_terms(_Scalar, params, "right", pelvis_pos, pelvis_rot, right_ankle, right_rot)
    q = ql + qr
    outside = [
        v < lo - LIMIT_TOLERANCE or v > hi + LIMIT_TOLERANCE
        for v, lo, hi in zip(q, params.joint_lower * 2, params.joint_upper * 2)
    ]
    return IKSolution(
        q=np.array(q),
        outside_limits=np.array(outside),
        unreachable=np.array([not ok_l, not ok_r]),
        near_straight_knee=np.array([q[3] < STRAIGHT_KNEE_GUARD, q[9] < STRAIGHT_KNEE_GUARD]),
    )
