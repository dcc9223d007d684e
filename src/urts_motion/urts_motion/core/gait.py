"""Timing of the walk, the ZMP reference and the ankle (swing-foot) paths.

A walk is: standing in double support (``start_hold``, so that the preview
tracker, which sees the first transfer coming, can start the CoM moving
gently instead of with a jerk; the cart-table ZMP would otherwise swing
centimetres the wrong way at t = 0); for each foothold a double-support
phase, in which the ZMP moves from the old stance foot to the new one, then a
single-support phase, in which the other foot swings to the foothold; then a
last double support that brings the ZMP back between the feet, and standing.

* ZMP reference (Section III.B, "ZMP path is obtained through the ankle
  path"): in single support at the stance sole centre, in double support a
  quintic blend between the two sole centres (no steps in p_ref, the first
  pitfall in the shared notes; its first two derivatives vanish at both ends).
* Swing ankle: a quintic spline through the lift-off ankle position, the apex
  (xy at the midpoint of the two footholds, z ``step_height`` above the
  higher one) and the landing position, with zero velocity and acceleration
  at both ends so q'' is continuous across touch-down. Orientation: the yaw
  blends between the two footholds' yaws and the tilt follows the ground
  gradient under the foot. A landing moved during the swing (step
  adjustment, step_adjustment.py) keeps that spline to the planned foothold
  and adds the move through ``smoothstep5`` from the moment it was decided
  to the landing, so the ankle's path, velocity and acceleration stay
  continuous.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.interpolate import make_interp_spline

from urts_common.robots import BipedParams

from .footsteps import Foothold, GroundHeight, flat_ground, wrap_angle
from .kinematics import rot_z

#: support[k] values.
DOUBLE, LEFT_STANCE, RIGHT_STANCE = 0, 1, -1


@dataclass(frozen=True)
class GaitParams:
    step_period: float = 0.36  # one double + one single support phase (s)
    double_support_ratio: float = 0.2
    step_height: float = 0.03  # swing apex above the higher foothold (m)
    start_hold: float = 0.2  # standing still before the first transfer (s)
    start_transfer: float = 0.4  # first double support, from standing (s)
    end_transfer: float = 0.4  # last double support, back to standing (s)
    end_hold: float = 1.0  # standing still at the end (s)

    @property
    def double_support(self) -> float:
        return self.step_period * self.double_support_ratio

    @property
    def single_support(self) -> float:
        return self.step_period - self.double_support


def smoothstep5(tau):
    """0 -> 1 with zero first and second derivatives at both ends."""
    t = np.clip(tau, 0.0, 1.0)
    return t**3 * (10.0 - 15.0 * t + 6.0 * t * t)


@dataclass(frozen=True)
class Step:
    """One step: double support [t_start, t_lift), swing [t_lift, t_land).

    ``planned_to`` and ``moved_at``: set when the landing was moved during the swing (at ``moved_at``) from
    ``planned_to`` to ``swing_to``.
    """

    t_start: float
    t_lift: float
    t_land: float
    swing_from: Foothold
    swing_to: Foothold
    stance: Foothold
    planned_to: Foothold | None = None
    moved_at: float = 0.0

    @property
    def aimed_at(self) -> Foothold:
        """The foothold the swing spline is drawn to (the planned one, if the landing was moved)."""
        return self.swing_to if self.planned_to is None else self.planned_to


@dataclass(frozen=True)
class Timeline:
    steps: list[Step]
    start_feet: tuple  # (first, second) footholds standing at t = t0
    t0: float
    duration: float  # end of the walk, including the final hold (absolute time)
    t_end_transfer: float  # start of the last double support


def build_timeline(
    footholds: list[Foothold], gait: GaitParams, t0: float = 0.0, first_transfer: float | None = None
) -> Timeline:
    """Phases for ``footholds`` as returned by ``plan_footholds``."""
    last = {footholds[0].side: footholds[0], footholds[1].side: footholds[1]}
    t = t0
    steps = []
    for i, target in enumerate(footholds[2:]):
        if i == 0 and first_transfer is None:
            t += gait.start_hold
        ds = (gait.start_transfer if first_transfer is None else first_transfer) if i == 0 else gait.double_support
        stance = last["right" if target.side == "left" else "left"]
        steps.append(Step(t, t + ds, t + ds + gait.single_support, last[target.side], target, stance))
        last[target.side] = target
        t = t + ds + gait.single_support
    return Timeline(steps, (footholds[0], footholds[1]), t0, t + gait.end_transfer + gait.end_hold, t)


def sole_centre(foot: Foothold, robot: BipedParams) -> np.ndarray:
    """xy of the sole's centre (``foot_x_offset`` ahead of the ankle)."""
    return foot.position[:2] + robot.foot_x_offset * np.array([np.cos(foot.yaw), np.sin(foot.yaw)])


def ankle_of(foot: Foothold, robot: BipedParams) -> np.ndarray:
    return foot.position + foot.rotation @ np.array([0.0, 0.0, robot.ankle_to_sole])


def _tilted(yaw, x, y, ground: GroundHeight, h: float = 1e-3):
    """Vectorised foot rotations: heading ``yaw`` and sole normal = ground normal."""
    gx = (ground(x + h, y) - ground(x - h, y)) / (2 * h)
    gy = (ground(x, y + h) - ground(x, y - h)) / (2 * h)
    if not (np.any(gx) or np.any(gy)):
        return rot_z(yaw)
    normal = np.stack([-gx, -gy, np.ones_like(gx)], -1)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    heading = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], -1)
    x_f = heading - np.sum(heading * normal, -1, keepdims=True) * normal
    x_f /= np.linalg.norm(x_f, axis=-1, keepdims=True)
    return np.stack([x_f, np.cross(normal, x_f), normal], -1)


@dataclass(frozen=True)
class GaitSamples:
    """Everything the gait fixes, sampled at t[k] (K samples)."""

    t: np.ndarray
    zmp_ref: np.ndarray  # (K, 2)
    ankle: dict  # side -> (K, 3) ankle positions
    foot_rotation: dict  # side -> (K, 3, 3)
    foot_yaw: dict  # side -> (K,)
    support: np.ndarray  # (K,) DOUBLE / LEFT_STANCE / RIGHT_STANCE
    step_index: np.ndarray  # (K,) index into timeline.steps, -1 before, len(steps) after


@lru_cache(maxsize=1)
def _swing_basis():
    """The swing-ankle spline's basis: the quintic through (0, a0), (0.5, apex),
    (1, a1) with zero first and second derivatives at both ends is linear in
    (a0, apex, a1), so it is this spline of the identity times those points
    (one spline for every step instead of one fit per step)."""
    zero = np.zeros(3)
    return make_interp_spline([0.0, 0.5, 1.0], np.eye(3), k=5, bc_type=([(1, zero), (2, zero)], [(1, zero), (2, zero)]))


def sample_gait(
    timeline: Timeline, t: np.ndarray, robot: BipedParams, gait: GaitParams, ground: GroundHeight = flat_ground
) -> GaitSamples:
    """ZMP reference, ankle poses and support state at times ``t``."""
    t = np.asarray(t, float)
    k = len(t)
    first, second = timeline.start_feet
    current = {first.side: first, second.side: second}
    zmp = np.empty((k, 2))
    ankle = {s: np.empty((k, 3)) for s in ("left", "right")}
    yaw = {s: np.empty(k) for s in ("left", "right")}
    support = np.full(k, DOUBLE)
    step_index = np.full(k, -1)

    def hold(mask, side, foot):
        ankle[side][mask] = ankle_of(foot, robot)
        yaw[side][mask] = foot.yaw

    standing_zmp = 0.5 * (sole_centre(first, robot) + sole_centre(second, robot))
    before = t < (timeline.steps[0].t_start if timeline.steps else timeline.t_end_transfer)
    zmp[before] = standing_zmp
    for side, foot in current.items():
        hold(before, side, foot)
    zmp_prev = standing_zmp
    for i, step in enumerate(timeline.steps):
        swing, stance = step.swing_to.side, step.stance.side
        in_step = (t >= step.t_start) & (t < step.t_land)
        ds = in_step & (t < step.t_lift)
        ss = in_step & (t >= step.t_lift)
        step_index[in_step] = i
        target = sole_centre(step.stance, robot)
        blend = smoothstep5((t[ds] - step.t_start) / (step.t_lift - step.t_start))[:, None]
        zmp[ds] = (1.0 - blend) * zmp_prev + blend * target
        zmp[ss] = target
        support[ss] = LEFT_STANCE if stance == "left" else RIGHT_STANCE
        hold(in_step, stance, step.stance)
        hold(ds, swing, step.swing_from)
        if ss.any():
            a0, a1 = ankle_of(step.swing_from, robot), ankle_of(step.aimed_at, robot)
            apex = 0.5 * (a0 + a1)
            apex[2] = max(a0[2], a1[2]) + gait.step_height
            tau = (t[ss] - step.t_lift) / (step.t_land - step.t_lift)
            ankle[swing][ss] = _swing_basis()(tau) @ np.vstack([a0, apex, a1])
            if step.planned_to is not None:
                moving = smoothstep5((t[ss] - step.moved_at) / (step.t_land - step.moved_at))[:, None]
                ankle[swing][ss] += moving * (ankle_of(step.swing_to, robot) - a1)
            dyaw = float(wrap_angle(step.swing_to.yaw - step.swing_from.yaw))
            yaw[swing][ss] = step.swing_from.yaw + dyaw * smoothstep5(tau)
        zmp_prev = target
        current[swing] = step.swing_to
    after = t >= timeline.t_end_transfer
    step_index[after] = len(timeline.steps)
    final_zmp = 0.5 * (sole_centre(current["left"], robot) + sole_centre(current["right"], robot))
    blend = smoothstep5((t[after] - timeline.t_end_transfer) / gait.end_transfer)[:, None]
    zmp[after] = (1.0 - blend) * zmp_prev + blend * final_zmp
    for side, foot in current.items():
        hold(after, side, foot)
    rotation = {s: _tilted(yaw[s], ankle[s][:, 0], ankle[s][:, 1], ground) for s in ankle}
    return GaitSamples(t, zmp, ankle, rotation, yaw, support, step_index)
