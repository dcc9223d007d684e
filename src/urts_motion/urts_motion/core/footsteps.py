"""Footholds from the smoothed path (Section III.B, in the paper's order).

1. Forward direction by finite differences of (sigma'_n); the CoM frames
   (CO_n) keep the torso upright (Z_b = Z_g) and Y_b = Z_b x X_b.
2. Left and right envelopes (sigma^2_n), (sigma^3_n) at +-L1/2 along Y_b.
3. Footholds (sigma^2_{k_n}), (sigma^3_{k_n}): subsequences of the envelopes
   at the step size, alternating feet.
4. Foothold z from the ground height, foot orientation from its gradient.

Turning (the paper leaves it open; decided here): the yaw of a foot relative
to the stance foot is limited per step, more for the foot on the inside of
the turn, which opens the stance (``max_yaw_open``), than for the other,
which only closes it (``max_yaw_close``). Where the path turns faster than
that allows, the advance along the path is shortened so the body yaw can
catch up (a 90-degree corner becomes a few turning steps nearly in place).
Every candidate step is checked against the stance foot: the swing sole must
stay on its own side by at least ``min_lateral`` and the two sole rectangles
must stay ``min_gap`` apart, so inner and outer feet never cross; a failing
step is shortened until it passes.

Starts from odometry (docs/motion.md, "Footstep planning robustness"): the
feet may stand a few cm beside or behind the path's start, facing any way.
A swing foot whose envelope point is too close to a stance foot that stands
off its own envelope is set outward beside it (at most
``max_lateral_push``), and no step lands more than ``max_stride`` ahead of or
behind the stance foot. A plan either ends with both feet side by side at
the path's end, facing its final heading, or raises a
``FootstepPlanningError`` whose ``code`` (``FootstepErrorCode``) says what
the caller can do about it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from urts_common.frames import wrap_angle
from urts_common.robots import BipedParams

from .kinematics import SIDES, rot_z
from .path_smoothing import SmoothPath

GroundHeight = Callable[[np.ndarray, np.ndarray], np.ndarray]


def flat_ground(x, y):
    return np.zeros(np.broadcast(np.asarray(x), np.asarray(y)).shape)


@dataclass(frozen=True)
class FootstepParams:
    #: m. With knee_bend 1.0 rad, 0.11 m every 0.36 s walks 0.30 m/s steady (issue 10); 0.09 m (0.25 m/s) was
    #: the default until session 8 (docs/decisions.md, "The 0.30 m/s gait").
    step_length: float = 0.11
    foot_spacing: float = 0.10  # L1, between the two envelopes (sole centre lines)
    max_yaw_open: float = 0.35  # rad, inner foot turning away from the stance foot
    max_yaw_close: float = 0.10  # rad, the other foot turning toward it
    min_lateral: float = 0.07  # sole centre beside the stance foot, in its frame
    min_gap: float = 0.01  # clearance between the two sole rectangles
    max_steps: int = 400
    max_stride: float = 0.12  # m, swing sole ahead of / behind the stance sole (nominal walks: <= 0.092)
    max_lateral_push: float = 0.10  # m, the most a foot is set outward of its envelope to clear the stance foot
    #: m, the swing sole at most this far beside the stance sole (in its frame). Farther, the trailing leg cannot
    #: reach its foot once the CoM is over the other one: a splice onto a path shifted sideways put the feet
    #: 0.166 m apart, the IK found the trailing foot out of reach at lift-off and the robot fell in pybullet.
    max_lateral: float = 0.14
    #: m, how far the leading foot steps along a path walked sideways (facing +-pi/2); the other foot closes up
    #: beside it: max_lateral - foot_spacing would put it at the legs' limit
    side_step: float = 0.035


@dataclass(frozen=True)
class Foothold:
    """Where one sole is put: ``position`` is the point of the sole under the ankle."""

    side: str  # "left" or "right"
    position: np.ndarray  # (3,)
    yaw: float
    rotation: np.ndarray  # (3, 3): yaw, then tilted to the ground normal
    path_s: float  # arc length of the path point this foothold belongs to


def body_frames(path: SmoothPath, s) -> np.ndarray:
    """(CO_n): rotation of the CoM frame at arc lengths ``s``, torso upright.

    X_b is the forward direction from finite differences of the path, Z_b =
    Z_g, Y_b = Z_b x X_b.
    """
    s = np.atleast_1d(np.asarray(s, float))
    pts = path.point_at(np.clip(np.concatenate([s - 1e-4, s + 1e-4]), 0.0, path.length))
    d = pts[len(s) :, :2] - pts[: len(s), :2]  # finite difference of sigma'
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    x_b = np.where(norm > 1e-12, d / np.maximum(norm, 1e-12), np.array([1.0, 0.0]))
    yaw = np.arctan2(x_b[:, 1], x_b[:, 0])
    return rot_z(yaw)


def envelopes(path: SmoothPath, s, foot_spacing: float):
    """(sigma^2_n), (sigma^3_n): left and right envelopes of the xy path at +-L1/2."""
    frames = body_frames(path, s)
    centre = path.point_at(np.atleast_1d(s))[:, :2]
    y_b = frames[:, :2, 1]
    return centre + 0.5 * foot_spacing * y_b, centre - 0.5 * foot_spacing * y_b


def ground_rotation(yaw: float, x: float, y: float, ground: GroundHeight, h: float = 1e-3) -> np.ndarray:
    """Foot orientation: heading ``yaw``, sole normal along the ground normal."""
    gx = (ground(x + h, y) - ground(x - h, y)) / (2 * h)
    gy = (ground(x, y + h) - ground(x, y - h)) / (2 * h)
    normal = np.array([-float(gx), -float(gy), 1.0])
    normal /= np.linalg.norm(normal)
    heading = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    x_f = heading - heading.dot(normal) * normal
    x_f /= np.linalg.norm(x_f)
    return np.column_stack([x_f, np.cross(normal, x_f), normal])


def make_foothold(side: str, xy, yaw: float, path_s: float, ground: GroundHeight) -> Foothold:
    x, y = float(xy[0]), float(xy[1])
    return Foothold(side, np.array([x, y, float(ground(x, y))]), float(yaw), ground_rotation(yaw, x, y, ground), path_s)


def sole_corners(foot: Foothold, robot: BipedParams) -> np.ndarray:
    """The four xy corners of a sole rectangle."""
    hl, hw = robot.foot_length / 2.0, robot.foot_width / 2.0
    local = np.array([[hl, hw], [hl, -hw], [-hl, -hw], [-hl, hw]]) + [robot.foot_x_offset, 0.0]
    c, s = np.cos(foot.yaw), np.sin(foot.yaw)
    return foot.position[:2] + local @ np.array([[c, s], [-s, c]])


def polygon_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Separation of two convex polygons along their best separating axis (<0: overlap).

    The candidate axes are the edge normals of both polygons, all projected at once.
    """
    edges = np.vstack([np.roll(a, -1, axis=0) - a, np.roll(b, -1, axis=0) - b])
    normals = np.column_stack([-edges[:, 1], edges[:, 0]]) / np.linalg.norm(edges, axis=1)[:, None]
    pa, pb = a @ normals.T, b @ normals.T  # (corners, axes)
    return float(np.max(np.maximum(pb.min(axis=0) - pa.max(axis=0), pa.min(axis=0) - pb.max(axis=0))))


def relative_pose(stance: Foothold, foot: Foothold):
    """(dx, dy, dyaw) of ``foot`` in the frame of ``stance``."""
    c, s = np.cos(stance.yaw), np.sin(stance.yaw)
    d = foot.position[:2] - stance.position[:2]
    return c * d[0] + s * d[1], -s * d[0] + c * d[1], float(wrap_angle(foot.yaw - stance.yaw))


def step_is_safe(stance: Foothold, foot: Foothold, params: FootstepParams, robot: BipedParams) -> bool:
    """Swing sole on its own side of the stance sole, rectangles apart."""
    _, dy, _ = relative_pose(stance, foot)
    if SIDES[foot.side] * dy < params.min_lateral:
        return False
    return polygon_gap(sole_corners(stance, robot), sole_corners(foot, robot)) >= params.min_gap


def within_stride(stance: Foothold, foot: Foothold, params: FootstepParams, robot: BipedParams = BipedParams()) -> bool:
    """Swing sole within ``max_stride`` ahead of or behind the stance sole, at most ``max_lateral`` beside it,
    and within the reach of the longest nominal stride from the hip: what the legs reach.

    The last is the leg's horizontal reach, hip to ankle, with the pelvis over the stance sole: ``hypot(dx,
    dy - hip_width / 2)`` at most what ``max_stride`` at ``foot_spacing`` needs. Each limit alone let a first
    step land 0.106 m ahead and 0.14 m beside the other foot, which then could not be reached at its lift-off
    (the knee straight in the pattern, a fall in the default mission of seed 5, session 7).

    Shortening the advance is what brings a start from feet that stand behind the path's start back within it.
    """
    dx, dy, _ = relative_pose(stance, foot)
    lateral = SIDES[foot.side] * dy
    hip = 0.5 * robot.hip_width
    reach = np.hypot(params.max_stride, params.foot_spacing - hip)
    return (
        abs(dx) <= params.max_stride
        and lateral <= params.max_lateral + 1e-9
        and np.hypot(dx, lateral - hip) <= reach + 1e-9
    )


class FootstepErrorCode(IntEnum):
    """Why a footstep plan failed, and what the caller (the behaviour layer) can do about it.

    * ``INVALID_INPUT``: the path is empty or the path or start feet are not finite (odometry not valid yet):
      nothing to plan from; wait for a valid pose and ask again.
    * ``NO_SAFE_FOOTHOLD``: no step from the current stance is safe and within the stride: the feet stand
      farther off the path than a step absorbs (more than ``max_lateral_push`` beside its envelopes, or more
      than ``max_stride`` behind its start); plan a path from where the robot stands.
    * ``STEP_LIMIT``: the plan did not reach the path's end within the step cap; ask for another path.
    """

    INVALID_INPUT = 1
    NO_SAFE_FOOTHOLD = 2
    STEP_LIMIT = 3


class FootstepPlanningError(RuntimeError):
    """A footstep plan that failed, with its ``code``.

    A RuntimeError, so a caller that caught the bare RuntimeError this replaces still catches it; the code's name
    ends the message, so a log line says which failure it was.
    """

    def __init__(self, code: FootstepErrorCode, message: str):
        super().__init__(f"{message} [{code.name}]")
        self.code = code


#: Below this advance (m) a step that does not fit turns less instead of stepping shorter.
MIN_ADVANCE = 0.01
#: An advance (m) the path's heading shortened below this is none: the body turns in place first.
MIN_ARC = 1e-4
#: Candidates tried per step: each halves the advance, or the turn once the advance is below MIN_ADVANCE.
SHRINKS = 12
#: Steps (m) of the outward push that sets a foot beside a stance foot standing off its envelope.
PUSH_INCREMENT = 0.005
#: Position (m) and yaw (rad) within which a foot stands at its place at the path's end.
END_TOLERANCE = 1e-6


def _other(side: str) -> str:
    return "right" if side == "left" else "left"


def _mean_yaw(a: float, b: float) -> float:
    """The yaw halfway between two yaws (a plain mean of 3.1 and -3.1 would face the other way)."""
    return a + 0.5 * float(wrap_angle(b - a))


def _max_heading_error(path: SmoothPath, s0: float, s1: float, yaw: float) -> float:
    s = np.linspace(s0, s1, 9)
    return float(np.max(np.abs(wrap_angle(path.heading_at(s) - yaw))))


def _advance(path: SmoothPath, s_cur: float, body_yaw: float, params: FootstepParams):
    """(s_from, s_next): where along the path this step starts and how far it may advance.

    The advance is halved while the path's heading over it runs more than ``max_yaw_open`` off the body yaw.
    Where it falls below MIN_ARC the body turns in place at s_from = s_cur toward the heading there; but if that
    heading is already within reach, the path kinks within MIN_ARC ahead (an OMPL path that doubles back on a
    spur: the spline reverses within a fraction of a millimetre), so the step starts just past the kink, at the
    shortest advance that failed, and turns toward the heading there. Turning toward the heading at s_cur, which
    the body already had, repeated the same two footholds until the step cap.

    The last MIN_ARC of a path is walked, not dropped: dropping it left any path whose length from the start
    was a whole number of steps unfinished when the float sum of the steps fell 1e-16 m short of its end.
    """
    s_next = min(path.length, s_cur + params.step_length)
    failed = None
    while s_next > s_cur + MIN_ARC and _max_heading_error(path, s_cur, s_next, body_yaw) > params.max_yaw_open:
        failed = s_next
        s_next = s_cur + 0.5 * (s_next - s_cur)
    if failed is None or s_next > s_cur + MIN_ARC:
        return s_cur, s_next
    if abs(float(wrap_angle(path.heading_at(s_cur) - body_yaw))) > params.max_yaw_open:
        return s_cur, s_cur
    return failed, failed


def _envelope_foothold(
    path: SmoothPath,
    stance: Foothold,
    side: str,
    s: float,
    yaw_scale: float,
    final_yaw: float,
    params: FootstepParams,
    ground: GroundHeight,
    facing: float = 0.0,
) -> Foothold:
    """The ``side`` foot on its envelope at ``s``, turned toward the path's heading there (plus ``facing``) as far
    as the yaw limits relative to the stance foot allow (times ``yaw_scale``)."""
    sign = SIDES[side]
    desired = float(path.heading_at(s)) + facing if path.length > 0 else final_yaw
    rel = sign * float(wrap_angle(desired - stance.yaw))
    rel = yaw_scale * np.clip(rel, -params.max_yaw_close, params.max_yaw_open)
    yaw = stance.yaw + sign * rel
    y_axis = np.array([-np.sin(yaw), np.cos(yaw)])
    return make_foothold(side, path.point_at(s)[:2] + sign * 0.5 * params.foot_spacing * y_axis, yaw, s, ground)


def _fits(stance: Foothold, foot: Foothold, params: FootstepParams, robot: BipedParams) -> bool:
    return step_is_safe(stance, foot, params, robot) and within_stride(stance, foot, params, robot)


def _pushed_beside(
    stance: Foothold, foot: Foothold, params: FootstepParams, robot: BipedParams, ground: GroundHeight
) -> Foothold | None:
    """``foot`` set outward along the stance foot's lateral axis by the least multiple of PUSH_INCREMENT (at most
    ``max_lateral_push``) that makes the step fit; None if none does.

    A stance foot that stands off its own envelope toward the swing foot's (feet from odometry a few cm beside
    the path) leaves the swing foot's envelope point too close to it, and neither a shorter step nor less turn
    moves that point sideways: the foot lands beside the stance foot instead, and the next step is back on its
    envelope.
    """
    outward = SIDES[foot.side] * np.array([-np.sin(stance.yaw), np.cos(stance.yaw)])
    for k in range(1, int(round(params.max_lateral_push / PUSH_INCREMENT)) + 1):
        xy = foot.position[:2] + k * PUSH_INCREMENT * outward
        moved = make_foothold(foot.side, xy, foot.yaw, foot.path_s, ground)
        if _fits(stance, moved, params, robot):
            return moved
    return None


def _drawn_in(stance: Foothold, foot: Foothold, params: FootstepParams, ground: GroundHeight) -> Foothold:
    """``foot`` moved toward the stance foot, along its lateral axis, to ``max_lateral`` beside it if it is
    farther: the feet come over to a path that lies sideways of them in steps the legs reach."""
    _, dy, _ = relative_pose(stance, foot)
    excess = SIDES[foot.side] * dy - params.max_lateral
    if excess <= 0.0:
        return foot
    inward = -SIDES[foot.side] * np.array([-np.sin(stance.yaw), np.cos(stance.yaw)])
    return make_foothold(foot.side, foot.position[:2] + excess * inward, foot.yaw, foot.path_s, ground)


def _next_foothold(
    path: SmoothPath,
    stance: Foothold,
    swing: str,
    s_from: float,
    s_next: float,
    final_yaw: float,
    params: FootstepParams,
    robot: BipedParams,
    ground: GroundHeight,
    facing: float = 0.0,
):
    """(foothold, its arc length) of the next step, or (None, s_from) if no candidate fits.

    Candidates: on the envelope, the advance halved while it is at least MIN_ADVANCE, then the turn halved in
    place (a sole rotated about the body centre sweeps its corners toward the stance sole). Only if none fits
    are the same candidates tried again set outward beside the stance foot, so a plan that needed no push is
    the same as before there was one.
    """
    for push in (False, True):
        s, yaw_scale = s_next, 1.0
        for _shrink in range(SHRINKS):
            foot = _drawn_in(
                stance,
                _envelope_foothold(path, stance, swing, s, yaw_scale, final_yaw, params, ground, facing),
                params,
                ground,
            )
            if push:
                foot = _pushed_beside(stance, foot, params, robot, ground)
                if foot is not None:
                    return foot, s
            elif _fits(stance, foot, params, robot):
                return foot, s
            if s - s_from > MIN_ADVANCE:
                s = s_from + 0.5 * (s - s_from)
            else:
                s, yaw_scale = s_from, 0.5 * yaw_scale
    return None, s_from


def _standing_at_end(feet, path: SmoothPath, final_yaw: float, params: FootstepParams) -> bool:
    """Whether both ``feet`` ({side: Foothold}) are at their places at the path's end: on their envelopes there,
    facing the final heading.

    Checked by place, not by the arc length a foot was planned for: a foot set outward beside the stance foot
    on a short path's last step is not there yet, and a foot kept from an earlier walk (replan_walk, stop_walk)
    carries the arc length of that walk's path (a 2 cm stop path ended with the feet 2.5 cm apart along it).
    """
    end = path.point_at(path.length)[:2]
    y_axis = np.array([-np.sin(final_yaw), np.cos(final_yaw)])
    places = {side: end + SIDES[side] * 0.5 * params.foot_spacing * y_axis for side in feet}
    return all(
        abs(float(wrap_angle(foot.yaw - final_yaw))) < END_TOLERANCE
        and float(np.linalg.norm(foot.position[:2] - places[side])) < END_TOLERANCE
        for side, foot in feet.items()
    )


def _check_inputs(path: SmoothPath, start_left: Foothold, start_right: Foothold) -> None:
    values = [path.control, path.s_table, start_left.position, start_right.position, [start_left.yaw, start_right.yaw]]
    if len(path.control) == 0 or not all(np.isfinite(v).all() for v in values):
        raise FootstepPlanningError(
            FootstepErrorCode.INVALID_INPUT,
            "footstep plan needs a non-empty path and start feet of finite numbers (odometry not valid yet?)",
        )


def plan_footholds(
    path: SmoothPath,
    start_left: Foothold,
    start_right: Foothold,
    params: FootstepParams = FootstepParams(),
    robot: BipedParams = BipedParams(),
    ground: GroundHeight = flat_ground,
    first_swing: str | None = None,
    start_s: float = 0.0,
    facing: float = 0.0,
) -> list[Foothold]:
    """Alternating footholds from the current stance to standing at the path's end.

    Returns the sequence of placed feet, starting with the two current feet
    (the one that does *not* swing first comes first), then one foothold per
    step; the last two are side by side at the end of the path, facing its
    final heading. The first swing foot is, unless given, the one on the
    inside of the path's first turn (it opens the stance). ``facing`` (rad)
    turns the body from the path's heading: pi walks the path backward (back
    steps), the feet on the body's own sides of it. Raises
    ``FootstepPlanningError`` (a RuntimeError) with a ``FootstepErrorCode``.
    """
    _check_inputs(path, start_left, start_right)
    length = path.length
    if first_swing is None:
        ahead = min(length, start_s + 3 * params.step_length)
        turn = wrap_angle(path.heading_at(ahead) + facing - _mean_yaw(start_left.yaw, start_right.yaw))
        first_swing = "left" if turn >= 0 else "right"
    sideways = abs(np.sin(facing)) > np.sin(np.pi / 4)
    if sideways:  # the foot on the side the body moves to leads every step pair
        first_swing = "left" if np.sin(facing) < 0 else "right"
    feet = {"left": start_left, "right": start_right}
    swing = first_swing
    placed = [feet[_other(swing)], feet[swing]]
    s_cur = start_s
    final_yaw = float(path.heading_at(length)) + facing if length > 0 else _mean_yaw(start_left.yaw, start_right.yaw)
    # A long path needs more steps than the cap allows: length / step length, plus turning.
    for _ in range(max(params.max_steps, int(3 * length / params.step_length))):
        if _standing_at_end(feet, path, final_yaw, params):
            return placed
        stance = feet[_other(swing)]
        body_yaw = _mean_yaw(stance.yaw, feet[swing].yaw)
        s_from, s_next = _advance(path, s_cur, body_yaw - facing, params)
        if sideways:  # the leading foot steps side_step along the path, the other closes up to it
            s_next = min(s_next, s_from + params.side_step) if swing == first_swing else s_from
        foot, s_next = _next_foothold(path, stance, swing, s_from, s_next, final_yaw, params, robot, ground, facing)
        if foot is None:
            off = np.linalg.norm(0.5 * (stance.position + feet[swing].position)[:2] - path.point_at(s_cur)[:2])
            raise FootstepPlanningError(
                FootstepErrorCode.NO_SAFE_FOOTHOLD,
                f"no safe foothold for the {swing} foot at s = {s_cur:.3f} m (the feet stand "
                f"{off:.3f} m off the path there)",
            )
        placed.append(foot)
        feet[swing] = foot
        s_cur = s_next
        swing = _other(swing)
    if _standing_at_end(feet, path, final_yaw, params):
        return placed
    raise FootstepPlanningError(
        FootstepErrorCode.STEP_LIMIT,
        f"footstep plan did not reach the end of the {length:.1f} m path in {len(placed) - 2} steps",
    )
