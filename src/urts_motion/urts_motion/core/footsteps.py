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
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, List, Optional

import numpy as np

from urts_common.robots import BipedParams

from .kinematics import SIDES, rot_z
from .path_smoothing import SmoothPath

GroundHeight = Callable[[np.ndarray, np.ndarray], np.ndarray]


def flat_ground(x, y):
    return np.zeros(np.broadcast(np.asarray(x), np.asarray(y)).shape)


def wrap_angle(a):
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class FootstepParams:
    step_length: float = 0.09
    foot_spacing: float = 0.10  # L1, between the two envelopes (sole centre lines)
    max_yaw_open: float = 0.35  # rad, inner foot turning away from the stance foot
    max_yaw_close: float = 0.10  # rad, the other foot turning toward it
    min_lateral: float = 0.07  # sole centre beside the stance foot, in its frame
    min_gap: float = 0.01  # clearance between the two sole rectangles
    max_steps: int = 400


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
    d = pts[len(s):, :2] - pts[: len(s), :2]  # finite difference of sigma'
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


#: Below this advance (m) a step that does not fit turns less instead of stepping shorter.
MIN_ADVANCE = 0.01


def _other(side: str) -> str:
    return "right" if side == "left" else "left"


def _max_heading_error(path: SmoothPath, s0: float, s1: float, yaw: float) -> float:
    s = np.linspace(s0, s1, 9)
    return float(np.max(np.abs(wrap_angle(path.heading_at(s) - yaw))))


def plan_footholds(
    path: SmoothPath,
    start_left: Foothold,
    start_right: Foothold,
    params: FootstepParams = FootstepParams(),
    robot: BipedParams = BipedParams(),
    ground: GroundHeight = flat_ground,
    first_swing: Optional[str] = None,
    start_s: float = 0.0,
) -> List[Foothold]:
    """Alternating footholds from the current stance to standing at the path's end.

    Returns the sequence of placed feet, starting with the two current feet
    (the one that does *not* swing first comes first), then one foothold per
    step; the last two are side by side at the end of the path. The first
    swing foot is, unless given, the one on the inside of the path's first
    turn (it opens the stance).
    """
    length = path.length
    if first_swing is None:
        ahead = min(length, start_s + 3 * params.step_length)
        turn = wrap_angle(path.heading_at(ahead) - 0.5 * (start_left.yaw + start_right.yaw))
        first_swing = "left" if turn >= 0 else "right"
    feet = {"left": start_left, "right": start_right}
    swing = first_swing
    placed = [feet[_other(swing)], feet[swing]]
    s_cur = start_s
    final_yaw = float(path.heading_at(length)) if length > 0 else 0.5 * (start_left.yaw + start_right.yaw)
    # A long path needs more steps than the cap allows: length / step length, plus turning.
    for _ in range(max(params.max_steps, int(3 * length / params.step_length))):
        stance = feet[_other(swing)]
        done = (
            s_cur >= length
            and abs(wrap_angle(stance.yaw - final_yaw)) < 1e-6
            and abs(wrap_angle(feet[swing].yaw - final_yaw)) < 1e-6
            and feet[swing].path_s >= length
            and stance.path_s >= length
        )
        if done:
            return placed
        body_yaw = stance.yaw + 0.5 * float(wrap_angle(feet[swing].yaw - stance.yaw))
        # Advance along the path, less where the heading runs ahead of the body.
        s_next = min(length, s_cur + params.step_length)
        budget = params.max_yaw_open
        while s_next > s_cur + 1e-4 and _max_heading_error(path, s_cur, s_next, body_yaw) > budget:
            s_next = s_cur + 0.5 * (s_next - s_cur)
        if s_next <= s_cur + 1e-4:
            s_next = s_cur
        sign = SIDES[swing]
        foot = None
        yaw_scale = 1.0
        for _shrink in range(12):
            desired = float(path.heading_at(s_next)) if length > 0 else final_yaw
            rel = sign * float(wrap_angle(desired - stance.yaw))
            rel = yaw_scale * np.clip(rel, -params.max_yaw_close, params.max_yaw_open)
            yaw = stance.yaw + sign * rel
            centre = path.point_at(s_next)[:2]
            y_axis = np.array([-np.sin(yaw), np.cos(yaw)])
            candidate = make_foothold(swing, centre + sign * 0.5 * params.foot_spacing * y_axis, yaw, s_next, ground)
            if step_is_safe(stance, candidate, params, robot):
                foot = candidate
                break
            if s_next - s_cur > MIN_ADVANCE:
                s_next = s_cur + 0.5 * (s_next - s_cur)
            else:
                # Turning in place (a start facing away from the path): a sole rotated about the body
                # centre sweeps its corners toward the stance sole, so the step turns less instead.
                s_next = s_cur
                yaw_scale *= 0.5
        if foot is None:
            raise RuntimeError(f"no safe foothold for the {swing} foot at s = {s_cur:.3f} m")
        placed.append(foot)
        feet[swing] = foot
        s_cur = s_next
        swing = _other(swing)
    raise RuntimeError(f"footstep plan did not reach the end of the {length:.1f} m path in {len(placed) - 2} steps")
