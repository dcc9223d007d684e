"""Balance stabilizer for a position-servoed biped: DCM tracking with ZMP feedback.

The walking pattern (walking.py) is planned open loop. This module closes the
loop on the measured state every control period, as the stabilizers of
position-controlled humanoids do (Kajita et al., "Biped walking stabilization
based on linear inverted pendulum tracking", IROS 2010; Englsberger et al.,
"Three-dimensional bipedal walking control based on divergent component of
motion", IEEE T-RO 2015; the DCM-tracking stabilizer of
jrl-umi3218/lipm_walking_controller). Everything is in the horizontal plane,
relative to the support, so drift of the robot in the world (feet slipping)
is not mistaken for a balance error.

Per period, with omega = sqrt(g / z_c) of the 3D-LIPM (paper eq. (6)):

1. CoM error relative to the support point s (the planned stance sole
   centre; the midpoint of the soles in double support), measured (joint
   encoders + pelvis attitude) against the reference (the pattern's q_r):
   ``e = (c_m - s_m) - (c_r - s_r)``; ``e'`` by a first-order filtered
   difference.
2. DCM error (Englsberger 2015, eq. (3)): ``xi_e = e + e' / omega``.
3. Desired ZMP (DCM tracking, Englsberger 2015, eq. (24) with the
   reference's own feedforward): ``p_d = p_r + (1 + k_xi / omega) xi_e + k_i
   int xi_e``, clipped into the support polygon shrunk by ``zmp_margin``.
   Under p_d the DCM dynamics xi' = omega (xi - p) leave ``xi_e' = -k_xi xi_e``.
4. Ankle strategy, foot damping control (Kajita 2010): the stance ankle's
   pitch and roll offsets move at ``ankle_zmp_gain`` times the error between
   p_d and the measured centre of pressure, so the contact torque is what is
   regulated. A swing ankle's offset turns its sole level in the world (the
   pelvis' measured tilt would otherwise land it on an edge); in double support
   both return to the pattern.
5. CoM admittance (Kajita 2010's ZMP feedback on the CoM): a leaky CoM offset
   d accelerated by ``-com_admittance (p_d - p_m)``, reaching the joints
   through :func:`shift_pelvis` (the pelvis moved by d / (dCoM/dpelvis) with
   the feet held by leg IK). Off by default: it made pushes worse.

Why the ankle carries the law: pybullet's servoed robot follows slow joint
commands like a kinematic chain but rocks on its feet at about 18 rad/s,
lightly damped, when its pelvis is moved fast; a DCM loop through the CoM
crosses over near omega with that resonance inside it and was unstable
(docs/motion.md, "Balance stabilizer").

Step adjustment (when |xi_e| is more than the polygon can absorb) is
step_adjustment.py's: the controller decides from this law's output, the
motion planner moves the landing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from urts_common.robots import GRAVITY, BipedParams

from .kinematics import biped_ik
from .mass_model import MassModel, PostureModel, posture

#: Joint indices (BIPED_JOINT_NAMES order) of the ankle pitch and roll of each leg.
ANKLE_PITCH = {"left": 4, "right": 10}
ANKLE_ROLL = {"left": 5, "right": 11}
#: A reference foot this much (m) above the other is swinging: the other is the stance foot.
SWING_CLEARANCE = 0.002


@dataclass(frozen=True)
class StabilizerParams:
    """Gains and limits of the balance stabilizer (see the module docstring for the law)."""

    period: float = 0.01  # control period (s)
    dcm_gain: float = 6.0  # k_xi (1/s): decay rate of the DCM error
    dcm_integral_gain: float = 0.0  # k_i (1/s^2)
    zmp_margin: float = 0.01  # m kept inside the sole edges
    velocity_time_constant: float = 0.02  # s, low-pass of the differentiated CoM error
    ankle_zmp_gain: float = 5.0  # rad/s of ankle offset rate per metre of ZMP error (foot damping control)
    ankle_leak: float = 2.0  # 1/s: the stance ankle's offset relaxes to the pattern at this rate
    unloaded_ankle_leak: float = 15.0  # 1/s: and a double-support ankle's (a swing one's with swing_level_gain 0)
    swing_level_gain: float = 20.0  # 1/s: a swing ankle's offset turns its sole level in the world at this rate
    max_ankle_offset: float = 0.15  # rad
    com_admittance: float = 0.0  # 1/s^2: CoM offset acceleration per metre of ZMP error (Kajita 2010)
    offset_leak: float = 2.0  # 1/s: the CoM offset relaxes to the pattern at this rate
    max_offset: float = 0.03  # m, cap on the CoM offset


def dcm(position, velocity, omega: float) -> np.ndarray:
    """Divergent component of motion xi = c + c'/omega (Englsberger 2015, eq. (3))."""
    return np.asarray(position, float) + np.asarray(velocity, float) / omega


def desired_zmp(zmp_ref, dcm_error, omega: float, gain: float, integral=0.0, integral_gain: float = 0.0) -> np.ndarray:
    """DCM tracking: p_d = p_r + (1 + k/omega) xi_e + k_i int xi_e (Englsberger 2015, eq. (24)).

    With p = p_d the DCM dynamics xi' = omega (xi - p) leave xi_e' = -k xi_e.
    """
    return (
        np.asarray(zmp_ref, float)
        + (1.0 + gain / omega) * np.asarray(dcm_error, float)
        + integral_gain * np.asarray(integral)
    )


def contains(polygon: np.ndarray, point) -> bool:
    """Whether ``point`` is inside the convex CCW ``polygon`` (N, 2), its edges included.

    On Python floats (a period tests one point against a polygon of four to eight corners, where numpy's
    per-call overhead was most of the cost), with the arithmetic of the inward edge normals that
    :func:`clip_to_polygon` projects on.
    """
    x, y = float(point[0]), float(point[1])
    corners = polygon.tolist()
    for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1]):
        ex, ey = bx - ax, by - ay
        length = math.sqrt(ex * ex + ey * ey)
        if not (x - ax) * (-ey / length) + (y - ay) * (ex / length) >= 0.0:
            return False
    return True


def clip_to_polygon(point, polygon: np.ndarray) -> np.ndarray:
    """The point of the convex CCW ``polygon`` (N, 2) nearest to ``point`` (itself when inside)."""
    p = np.asarray(point, float)
    if contains(polygon, p):
        return p
    best, best_d = p, np.inf
    for a, e in zip(polygon, np.roll(polygon, -1, axis=0) - polygon):
        s = float(np.clip(np.dot(p - a, e) / np.dot(e, e), 0.0, 1.0))
        c = a + s * e
        d = float(np.dot(p - c, p - c))
        if d < best_d:
            best, best_d = c, d
    return best


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain) of (N, 2) points."""
    pts = sorted(map(tuple, np.asarray(points, float).tolist()))
    if len(pts) <= 2:
        return np.array(pts)

    def turns_left(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]) > 0

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and not turns_left(out[-2], out[-1], p):
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(list(reversed(pts)))
    return np.array(lower[:-1] + upper[:-1])


def sole_rectangle(ankle_xy, yaw: float, robot: BipedParams, margin: float = 0.0) -> np.ndarray:
    """CCW corners (4, 2) of a flat sole under an ankle at ``ankle_xy`` facing ``yaw``, shrunk by ``margin``."""
    hl, hw = robot.foot_length / 2.0 - margin, robot.foot_width / 2.0 - margin
    local = np.array([[hl, -hw], [hl, hw], [-hl, hw], [-hl, -hw]]) + [robot.foot_x_offset, 0.0]
    c, s = np.cos(yaw), np.sin(yaw)
    return np.asarray(ankle_xy, float)[:2] + local @ np.array([[c, s], [-s, c]])


@dataclass(frozen=True)
class BodyState:
    """What the stabilizer compares, for the reference or the measurement, in a yaw-aligned frame at the pelvis.

    ``com``, ``ankles`` and ``foot_rotations`` (side -> (3,), (3, 3)) are relative to the pelvis, in axes that
    are the world's turned by the pelvis yaw (so roll and pitch of the measured pelvis are in them, its yaw
    is not).
    """

    com: np.ndarray
    ankles: dict
    foot_rotations: dict

    @cached_property
    def foot_yaw(self) -> dict:
        """Each foot's yaw (rad) from its rotation, once per state (the support point and polygon read it)."""
        return {side: float(np.arctan2(r[1, 0], r[0, 0])) for side, r in self.foot_rotations.items()}


class BodyModel:
    """CoM and ankles from joint angles and the pelvis attitude (the mass model of the URDF, leg FK)."""

    def __init__(self, robot: BipedParams = BipedParams()):
        self.robot = robot
        self.posture_model = PostureModel.from_mass_model(MassModel.from_params(robot))

    def state(self, q, roll: float = 0.0, pitch: float = 0.0) -> BodyState:
        """The body at joints ``q`` with the pelvis turned by ``roll`` and ``pitch`` (yaw-aligned frame)."""
        com, ankles, feet = posture(self.posture_model, np.asarray(q, float).tolist(), float(roll), float(pitch))
        return BodyState(
            np.array(com),
            {side: np.array(a) for side, a in ankles.items()},
            {side: np.array(r) for side, r in feet.items()},
        )

    def states(self, qs, tilts) -> list:
        """:meth:`state` of several (q, (roll, pitch)) (a period needs two)."""
        return [self.state(q, roll, pitch) for q, (roll, pitch) in zip(qs, tilts)]


def relative_to_pelvis(point_xy, pelvis_xy, pelvis_yaw: float) -> np.ndarray:
    """A world xy point (e.g. the measured centre of pressure) in the pelvis' yaw-aligned frame."""
    d = np.asarray(point_xy, float)[:2] - np.asarray(pelvis_xy, float)[:2]
    c, s = np.cos(pelvis_yaw), np.sin(pelvis_yaw)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


def support_of(reference: BodyState) -> str:
    """ "left", "right" (the stance foot) or "double", from how high each reference ankle is."""
    dz = reference.ankles["left"][2] - reference.ankles["right"][2]
    if dz > SWING_CLEARANCE:
        return "right"
    if dz < -SWING_CLEARANCE:
        return "left"
    return "double"


def support_point(body: BodyState, support: str, robot: BipedParams) -> np.ndarray:
    """xy of the support: the stance sole centre, or the midpoint of both in double support."""

    def sole(side):
        yaw = body.foot_yaw[side]
        return body.ankles[side][:2] + robot.foot_x_offset * np.array([np.cos(yaw), np.sin(yaw)])

    if support == "double":
        return 0.5 * (sole("left") + sole("right"))
    return sole(support)


def support_polygon(body: BodyState, support: str, robot: BipedParams, margin: float) -> np.ndarray:
    """The support polygon (CCW, xy) under ``body``, shrunk by ``margin``."""
    yaw = body.foot_yaw
    if support != "double":
        return sole_rectangle(body.ankles[support][:2], yaw[support], robot, margin)
    return convex_hull(np.vstack([sole_rectangle(body.ankles[s][:2], yaw[s], robot, margin) for s in yaw]))


@dataclass(frozen=True)
class StabilizerOutput:
    q: np.ndarray  # (12,) stabilized joint targets
    com_offset: np.ndarray  # (2,) commanded CoM shift, yaw-aligned frame (m)
    ankle_offset: dict  # side -> (2,) pitch, roll offset added to that ankle (rad)
    com_error: np.ndarray  # (2,) e (m)
    dcm_error: np.ndarray  # (2,) xi_e (m)
    desired_zmp: np.ndarray  # (2,) p_d relative to the support point (m), after clipping
    support: str
    capturable: bool  # p_d needed no clipping: the DCM error is within what the polygon absorbs


class BalanceStabilizer:
    """The law of the module docstring, one control period per :meth:`step`.

    ``com_height`` (z_c, which sets omega) and ``com_gain`` (dCoM/dpelvis) are the walking model's: build it
    with :meth:`for_walking`.
    """

    def __init__(self, params: StabilizerParams, robot: BipedParams, com_height: float, com_gain: float):
        self.params = params
        self.robot = robot
        self.omega = float(np.sqrt(GRAVITY / com_height))
        self.com_gain = com_gain
        self.body = BodyModel(robot)
        self.reset()

    @classmethod
    def for_walking(cls, model, params: StabilizerParams = StabilizerParams()) -> BalanceStabilizer:
        """The stabilizer of the patterns ``model`` (a walking.WalkingModel) plans."""
        return cls(params, model.robot, model.com_height, model.com_gain)

    def reset(self) -> None:
        self.offset = np.zeros(2)
        self.offset_rate = np.zeros(2)
        self.ankle = {"left": np.zeros(2), "right": np.zeros(2)}
        self.error_rate = np.zeros(2)
        self.dcm_integral = np.zeros(2)
        self._last_error = None
        self._last_support = None

    def step(self, q_ref, q, tilt=(0.0, 0.0), measured_zmp=None) -> StabilizerOutput:
        """One period: reference joints ``q_ref``, measured joints ``q`` and pelvis ``tilt`` = (roll, pitch).

        ``measured_zmp``: the centre of pressure, xy relative to the pelvis in the yaw-aligned frame, or None
        (no contact, no ZMP feedback). The ZMP reference is the support point: the walking pattern puts the
        ZMP at the stance sole's centre in single support (gait.sample_gait), and in double support, where
        it moves from one sole to the other, the law uses p_d only for reporting.
        """
        p, robot, omega, dt = self.params, self.robot, self.omega, self.params.period
        reference, measured = self.body.states([q_ref, q], [(0.0, 0.0), tilt])
        support = support_of(reference)
        s_ref = support_point(reference, support, robot)
        s_meas = support_point(measured, support, robot)
        error = (measured.com[:2] - s_meas) - (reference.com[:2] - s_ref)
        if self._last_error is None or _switches_anchor(self._last_support, support):
            raw_rate = self.error_rate  # the anchor moved to another foot: the jump across it is no velocity
        else:
            raw_rate = (error - self._last_error) / dt
        alpha = dt / (p.velocity_time_constant + dt)
        self.error_rate = self.error_rate + alpha * (raw_rate - self.error_rate)
        self._last_error, self._last_support = error, support
        xi_error = dcm(error, self.error_rate, omega)
        self.dcm_integral = self.dcm_integral + dt * xi_error
        wanted = desired_zmp(np.zeros(2), xi_error, omega, p.dcm_gain, self.dcm_integral, p.dcm_integral_gain)
        polygon = support_polygon(reference, support, robot, p.zmp_margin) - s_ref
        inside = contains(polygon, wanted)
        p_d = wanted if inside else clip_to_polygon(wanted, polygon)
        capturable = inside or bool(np.allclose(p_d, wanted))
        zmp_error = np.zeros(2) if measured_zmp is None else p_d - (np.asarray(measured_zmp, float)[:2] - s_meas)
        self._ankle_strategy(support, zmp_error, reference, measured)
        self._com_admittance(zmp_error)
        # With no CoM offset (com_admittance 0, the default) the shift is the identity: skip its leg IK (15 % of a
        # step).
        q_base = (
            shift_pelvis(robot, reference, self.offset, self.com_gain) if self.offset.any() else np.array(q_ref, float)
        )
        q_cmd = apply_ankle_offset(q_base, self.ankle)
        return StabilizerOutput(
            q_cmd,
            self.offset.copy(),
            {k: v.copy() for k, v in self.ankle.items()},
            error,
            xi_error,
            p_d,
            support,
            capturable,
        )

    def _ankle_strategy(self, support: str, zmp_error: np.ndarray, reference: BodyState, measured: BodyState) -> None:
        """Foot damping control on the stance foot: a ZMP behind the desired one gets more ankle pitch (toes
        pressed down), one to the left of it more ankle roll (the sole's right edge pressed down).

        Each foot keeps its own offset. A swing foot's offset turns its measured sole (joints and pelvis tilt)
        towards the pattern's attitude in the world, the ground's, so that a foot swung by a tilted body lands
        flat instead of on an edge (``swing_level_gain``; the offset integrates the sole's tilt, so the law
        converges to a level sole whatever the pelvis does). In double support (where the same offset on both
        ankles would only strain the closed chain: the measured ZMP is the pair's, not a foot's) both return to
        the pattern.
        """
        p = self.params
        for side in ("left", "right"):
            if side == support:
                rate = p.ankle_zmp_gain * np.array([zmp_error[0], -zmp_error[1]]) - p.ankle_leak * self.ankle[side]
            elif support != "double" and p.swing_level_gain > 0.0:
                tilt = sole_attitude_error(reference.foot_rotations[side], measured.foot_rotations[side])
                rate = -p.swing_level_gain * tilt
            else:
                rate = -p.unloaded_ankle_leak * self.ankle[side]
            self.ankle[side] = np.clip(self.ankle[side] + p.period * rate, -p.max_ankle_offset, p.max_ankle_offset)

    def _com_admittance(self, zmp_error: np.ndarray) -> None:
        """The CoM accelerated against the ZMP error (cart-table p = c - c''/omega^2; Kajita 2010), leaky."""
        p = self.params
        accel = -p.com_admittance * zmp_error - p.offset_leak * (2.0 * self.offset_rate + p.offset_leak * self.offset)
        self.offset_rate = self.offset_rate + p.period * accel
        self.offset = self.offset + p.period * self.offset_rate
        norm = float(np.linalg.norm(self.offset))
        if norm > p.max_offset:
            self.offset *= p.max_offset / norm
            self.offset_rate[:] = 0.0


def sole_attitude_error(reference_rotation, measured_rotation) -> np.ndarray:
    """(pitch, roll) of the measured sole relative to the reference one (rad, small angles), in the ankle offsets'
    order: an ankle pitch or roll offset of d turns its sole by about d about the same axis."""
    e = np.asarray(reference_rotation).T @ np.asarray(measured_rotation)
    return np.array([e[0, 2], e[2, 1]])


def _switches_anchor(previous, support) -> bool:
    return previous is not None and previous != support


def shift_pelvis(robot: BipedParams, reference: BodyState, shift_xy, com_gain: float) -> np.ndarray:
    """Joint angles that move the pelvis of the upright ``reference`` body by ``shift_xy / com_gain``
    (yaw-aligned frame) with its feet held.

    ``com_gain`` is dCoM/dpelvis (walking.WalkingModel.com_gain, about 0.67): shifting the CoM by d needs
    the pelvis to move d / com_gain, since the legs (70 % of the mass) stay behind.
    """
    shift = np.zeros(3)
    shift[:2] = np.asarray(shift_xy, float) / com_gain
    feet = [(reference.ankles[side] - shift, reference.foot_rotations[side]) for side in ("left", "right")]
    return biped_ik(robot, np.zeros(3), np.eye(3), *feet[0], *feet[1]).q


def apply_ankle_offset(q, ankle_offset: dict) -> np.ndarray:
    """Add each side's (pitch, roll) ankle offset to its ankle joints."""
    q = np.array(q, float)
    for side, (pitch, roll) in ankle_offset.items():
        q[ANKLE_PITCH[side]] += pitch
        q[ANKLE_ROLL[side]] += roll
    return q
