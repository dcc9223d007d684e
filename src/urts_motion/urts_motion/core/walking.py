"""Biped walking pattern (Section III.B, Fig. 4): path -> joint reference r[k] = q_r[k].

The order is the paper's: smoothed path -> CoM frames and envelopes ->
footholds -> ankle paths -> ZMP reference -> CoM by 3D-LIPM preview control
-> pelvis pose -> IK -> q, q', q''.

Decisions beyond the paper, each for a reason:

* The LIPM CoM is the whole-body CoM. The pelvis position is solved for so
  that the CoM of the full link model (mass_model) equals it at every
  sample (the legs carry 70 % of the mass, so pelvis and CoM differ by
  centimetres during swing): Newton steps on the pelvis xy with the
  standing-pose Jacobian dCoM/dpelvis (~0.67 I; it varies by ~10 % over a
  gait, so each step shrinks the error ~10 times).
* The pelvis height above the ground is fixed by a nominal knee bend, so the
  knees never straighten (the straight-knee singularity of the notes); z_c
  is the whole-body CoM height in that posture.
* The pelvis (CO_n) yaw is the mean of the two foot yaws: it follows the path
  heading through the footholds and keeps both hip yaws small.
* Dynamics filter: the cart-table model of eq. (6) ignores that the swing
  leg (8 of 23 kg) accelerates; the multibody ZMP of eq. (5) of the first
  pattern misses the reference by ~3 cm RMS at 0.25 m/s. Each pass feeds that
  error through the same preview tracker and subtracts the resulting CoM
  shift (Kajita et al., IROS 2003); two passes bring it to ~5 mm. Without
  it the robot falls in pybullet above ~0.2 m/s.
* q' and q'' come from central differences of the sampled q (np.gradient),
  the same operator a consumer would use, so they are consistent with q by
  construction and stay local (replanning changes only samples after the
  splice and two before it).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from urts_common.robots import BipedParams

from .footsteps import (
    Foothold,
    FootstepErrorCode,
    FootstepParams,
    FootstepPlanningError,
    GroundHeight,
    flat_ground,
    make_foothold,
    plan_footholds,
    wrap_angle,
)
from .gait import GaitParams, GaitSamples, Timeline, build_timeline, sample_gait, sole_centre
from .kinematics import IKSolution, biped_ik, rot_z
from .lipm_preview import CoMTrajectory, LipmState, PreviewGains, PreviewParams, preview_gains, track_zmp
from .mass_model import MassModel, com_of_links, link_positions, multibody_zmp
from .path_smoothing import SmoothPath, smooth_path


@dataclass(frozen=True)
class WalkingParams:
    footsteps: FootstepParams = field(default_factory=FootstepParams)
    gait: GaitParams = field(default_factory=GaitParams)
    dt: float = 0.005  # pattern sample time (s), the preview tracker's too (its horizon and weights: PreviewParams)
    knee_bend: float = 1.0  # rad, nominal knee angle; sets the pelvis height and the legs' reach (0.11 m steps)
    path_density: int = 10  # interpolation density D of the path post-processing
    pelvis_solve_updates: int = 2  # Newton updates of the pelvis xy in the first pelvis solve
    filter_pass_updates: int = 1  # and in each dynamics-filter pass (warm-started)
    dynamics_filter_passes: int = 2


class WalkingModel:
    """What a walk is planned with: robot, mass model, posture and preview gains.

    Build it once (the Riccati solve and the URDF parse are the costly part);
    every plan and replan reuses it.
    """

    def __init__(
        self,
        params: WalkingParams = WalkingParams(),
        robot: BipedParams = BipedParams(),
        ground: GroundHeight = flat_ground,
    ):
        self.params = params
        self.robot = robot
        self.ground = ground
        self.mass = MassModel.from_params(robot)
        a, b = robot.thigh, robot.shank
        hip_to_ankle = np.sqrt(a * a + b * b + 2 * a * b * np.cos(params.knee_bend))
        self.pelvis_height = robot.ankle_to_sole + hip_to_ankle + robot.hip_drop
        left, right = standing_feet(np.zeros(2), 0.0, params.footsteps.foot_spacing, flat_ground)
        pelvis = np.array([0.0, 0.0, self.pelvis_height])
        ik = self._ik(
            pelvis[None],
            np.zeros(1),
            {"left": _ankles(left, robot), "right": _ankles(right, robot)},
            {"left": left.rotation[None], "right": right.rotation[None]},
        )
        com = self.mass.com(pelvis[None], np.eye(3)[None], ik.q)[0]
        self.com_height = float(com[2])
        # dCoM_x/dpelvis_x with the feet fixed (the xy block is ~ this times I).
        shifted = pelvis + np.array([1e-4, 0.0, 0.0])
        ik_shifted = self._ik(
            shifted[None],
            np.zeros(1),
            {"left": _ankles(left, robot), "right": _ankles(right, robot)},
            {"left": left.rotation[None], "right": right.rotation[None]},
        )
        self.com_gain = float((self.mass.com(shifted[None], np.eye(3)[None], ik_shifted.q)[0, 0] - com[0]) / 1e-4)
        #: CoM minus pelvis position when standing, the start of the pelvis iteration.
        self.com_offset = com - pelvis
        #: The joints of a standing walk (the CoM over the middle of the soles), where every pattern starts and ends.
        self.standing_q = self._standing_posture(left, right)
        self.gains: PreviewGains = preview_gains(PreviewParams(self.com_height, params.dt))

    def _standing_posture(self, left: Foothold, right: Foothold) -> np.ndarray:
        middle = 0.5 * (sole_centre(left, self.robot) + sole_centre(right, self.robot))
        ankle = {"left": _ankles(left, self.robot), "right": _ankles(right, self.robot)}
        rotation = {"left": left.rotation[None], "right": right.rotation[None]}
        _, ik, _ = self.body_from_com(middle[None, :2], np.zeros(1), np.zeros(1), ankle, rotation, links_wanted=False)
        return ik.q[0]

    def _ik(self, pelvis_pos, pelvis_yaw, ankle, foot_rot) -> IKSolution:
        return biped_ik(
            self.robot,
            pelvis_pos,
            rot_z(pelvis_yaw),
            ankle["left"],
            foot_rot["left"],
            ankle["right"],
            foot_rot["right"],
        )

    def body_from_com(self, com_xy, ground_z, pelvis_yaw, ankle, foot_rot, guess=None, updates=None, links_wanted=True):
        """Pelvis positions (K, 3) whose whole-body CoM is ``com_xy``, the IK there and the link CoMs (K, L, 3).

        ``guess`` (K, 2) warm-starts the pelvis xy (the dynamics-filter passes
        move the CoM by millimetres, so one update then suffices). The pose
        returned is the last one evaluated, so its IK and links are exact;
        without ``links_wanted`` the last link evaluation is skipped (None).
        """
        pelvis = np.empty((len(com_xy), 3))
        pelvis[:, :2] = com_xy - self.com_offset[:2] if guess is None else guess
        pelvis[:, 2] = ground_z + self.pelvis_height
        rot = rot_z(pelvis_yaw)
        updates = self.params.pelvis_solve_updates if updates is None else updates
        for update in range(updates + 1):
            ik = self._ik(pelvis, pelvis_yaw, ankle, foot_rot)
            if update == updates and not links_wanted:
                return pelvis, ik, None
            links = link_positions(self.mass, pelvis, rot, ik.q)
            if update == updates:
                return pelvis, ik, links
            pelvis[:, :2] += (com_xy - com_of_links(self.mass, links)[:, :2]) / self.com_gain


def _ankles(foot: Foothold, robot: BipedParams) -> np.ndarray:
    return (foot.position + foot.rotation @ np.array([0.0, 0.0, robot.ankle_to_sole]))[None]


def standing_feet(centre_xy, yaw: float, foot_spacing: float, ground: GroundHeight = flat_ground):
    """(left, right) footholds of a robot standing at ``centre_xy`` facing ``yaw``."""
    y_axis = np.array([-np.sin(yaw), np.cos(yaw)])
    c = np.asarray(centre_xy, float)[:2]
    return (
        make_foothold("left", c + 0.5 * foot_spacing * y_axis, yaw, 0.0, ground),
        make_foothold("right", c - 0.5 * foot_spacing * y_axis, yaw, 0.0, ground),
    )


@dataclass(frozen=True)
class WalkingPattern:
    """A planned walk sampled at t[k] = t0 + k dt.

    ``q``, ``qd``, ``qdd`` (K, 12) in BIPED_JOINT_NAMES order are the
    reference r[k]; the rest is what it was built from (for viewing, tests
    and replanning).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    com: np.ndarray  # (K, 3) CoM of the 3D-LIPM, eq. (6) (before the dynamics filter)
    com_velocity: np.ndarray  # (K, 2)
    com_acceleration: np.ndarray  # (K, 2)
    zmp_ref: np.ndarray  # (K, 2)
    zmp_cart_table: np.ndarray  # (K, 2): C x_bar of the planned CoM
    pelvis: np.ndarray  # (K, 3)
    pelvis_yaw: np.ndarray  # (K,)
    gait: GaitSamples
    ik: IKSolution
    footholds: list[Foothold]
    timeline: Timeline
    lipm: CoMTrajectory
    corrections: list[CoMTrajectory]  # dynamics-filter passes (CoM shifts subtracted from lipm)
    path: SmoothPath
    facing: float = 0.0  # rad, the body's yaw from the path's heading (pi: walked backward)

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def index_at(self, t: float) -> int:
        return int(np.clip(np.ceil((t - self.t[0]) / self.dt - 1e-9), 0, len(self.t) - 1))

    def window(self, t_from: float, duration: float) -> slice:
        """Sample slice covering [t_from, t_from + duration] (the rolling window the node streams)."""
        k0 = self.index_at(t_from)
        k1 = min(len(self.t), k0 + int(np.ceil(duration / self.dt)) + 1)
        return slice(k0, k1)


def _differentiate(q: np.ndarray, dt: float):
    qd = np.gradient(q, dt, axis=0)
    return qd, np.gradient(qd, dt, axis=0)


def _join(old, new, k: int, k_from: int = 0):
    return np.concatenate([old[k_from:k], new])


def _join_lipm(old: CoMTrajectory, new: CoMTrajectory, k: int, k_from: int = 0) -> CoMTrajectory:
    return CoMTrajectory(
        _join(old.position, new.position, k, k_from),
        _join(old.velocity, new.velocity, k, k_from),
        _join(old.acceleration, new.acceleration, k, k_from),
        _join(old.zmp, new.zmp, k, k_from),
        _join(old.error_sum, new.error_sum, k, k_from),
        new.final,
    )


def _pattern_from(
    model: WalkingModel,
    path: SmoothPath,
    footholds,
    timeline: Timeline,
    t: np.ndarray,
    start: LipmState,
    keep: WalkingPattern | None = None,
    k_keep: int = 0,
    facing: float = 0.0,
    k_from: int = 0,
) -> WalkingPattern:
    """Pattern samples at ``t``; with ``keep``, joined after ``keep``'s samples ``k_from`` .. ``k_keep`` - 1.

    Every tracker (the LIPM one and each dynamics-filter pass) resumes from
    its own state at the splice, which is what keeps a replan continuous.
    """
    robot, ground, dt = model.robot, model.ground, model.params.dt
    gait = sample_gait(timeline, t, robot, model.params.gait, ground)
    lipm = track_zmp(model.gains, gait.zmp_ref, start)
    ground_z = ground(gait.zmp_ref[:, 0], gait.zmp_ref[:, 1])
    yl, yr = gait.foot_yaw["left"], gait.foot_yaw["right"]
    pelvis_yaw = yl + 0.5 * wrap_angle(yr - yl)
    com_xy = lipm.position.copy()
    pelvis, ik, links = model.body_from_com(com_xy, ground_z, pelvis_yaw, gait.ankle, gait.foot_rotation)
    # Dynamics filter: move the CoM by what the preview tracker makes of the
    # multibody ZMP error, eq. (5) minus the reference (Kajita et al. 2003).
    # The multibody ZMP of the new samples comes from their own links only (one-sided differences at the
    # splice). The kept samples are the final pass's: put in front of an earlier pass's links they made the
    # finite-difference accelerations at the splice spike by (correction) / dt^2, the corrections jump, and
    # a replan along the very same path fell in pybullet within 2 s.
    corrections = []
    for j in range(model.params.dynamics_filter_passes):
        zmp_mb = multibody_zmp(model.mass, links, dt, model.gains.params.gravity)
        resume = keep.corrections[j].state(k_keep) if keep is not None else LipmState.at_rest(np.zeros(2))
        corr = track_zmp(model.gains, zmp_mb - gait.zmp_ref, resume)
        com_xy = com_xy - corr.position
        last_pass = j == model.params.dynamics_filter_passes - 1
        pelvis, ik, links = model.body_from_com(
            com_xy,
            ground_z,
            pelvis_yaw,
            gait.ankle,
            gait.foot_rotation,
            guess=pelvis[:, :2] - corr.position / model.com_gain,
            updates=model.params.filter_pass_updates,
            links_wanted=not last_pass,
        )
        corrections.append(corr)
    com = np.column_stack([lipm.position, ground_z + model.com_height])
    if keep is not None and k_keep > k_from:
        k, k0 = k_keep, k_from
        t = _join(keep.t, t, k, k0)
        ik = IKSolution(
            _join(keep.q, ik.q, k, k0),
            _join(keep.ik.outside_limits, ik.outside_limits, k, k0),
            _join(keep.ik.unreachable, ik.unreachable, k, k0),
            _join(keep.ik.near_straight_knee, ik.near_straight_knee, k, k0),
        )
        gait = GaitSamples(
            t,
            _join(keep.gait.zmp_ref, gait.zmp_ref, k, k0),
            {s: _join(keep.gait.ankle[s], gait.ankle[s], k, k0) for s in gait.ankle},
            {s: _join(keep.gait.foot_rotation[s], gait.foot_rotation[s], k, k0) for s in gait.ankle},
            {s: _join(keep.gait.foot_yaw[s], gait.foot_yaw[s], k, k0) for s in gait.ankle},
            _join(keep.gait.support, gait.support, k, k0),
            _join(keep.gait.step_index, gait.step_index, k, k0),
        )
        lipm = _join_lipm(keep.lipm, lipm, k, k0)
        corrections = [_join_lipm(old, new, k, k0) for old, new in zip(keep.corrections, corrections)]
        pelvis, pelvis_yaw, com = (
            _join(keep.pelvis, pelvis, k, k0),
            _join(keep.pelvis_yaw, pelvis_yaw, k, k0),
            _join(keep.com, com, k, k0),
        )
    qd, qdd = _differentiate(ik.q, dt)
    return WalkingPattern(
        t,
        ik.q,
        qd,
        qdd,
        com,
        lipm.velocity,
        lipm.acceleration,
        gait.zmp_ref,
        lipm.zmp,
        pelvis,
        pelvis_yaw,
        gait,
        ik,
        list(footholds),
        timeline,
        lipm,
        corrections,
        path,
        facing,
    )


def _times(t0: float, t_end: float, dt: float) -> np.ndarray:
    return t0 + dt * np.arange(int(np.floor((t_end - t0) / dt + 1e-9)) + 1)


def _walk_path(model: WalkingModel, path_points) -> SmoothPath:
    """The smoothed path of a walk; an empty one is a FootstepPlanningError (INVALID_INPUT), not an IndexError
    deep in the planner."""
    if isinstance(path_points, SmoothPath):
        return path_points
    points = np.asarray(path_points, float)
    if points.size == 0:
        raise FootstepPlanningError(FootstepErrorCode.INVALID_INPUT, "walk along an empty path")
    return smooth_path(points[:, :2], model.params.path_density)


#: m: feet that stand farther than this beside a walk's path join it by a leg first (joined_path)
JOIN_BESIDE = 0.1
#: m: that leg meets the path this far past the path's point nearest to the feet
JOIN_AHEAD = 0.3


def _nearest_on(points: np.ndarray, position: np.ndarray):
    """(arc length, distance) of the point of the polyline ``points`` (N, 2) nearest to ``position``, and the
    polyline's cumulative arc length (N,)."""
    s = _arc_lengths(points)
    edges = np.diff(points, axis=0)
    lengths = np.diff(s)
    along = np.clip(np.einsum("ij,ij->i", position - points[:-1], edges) / np.maximum(lengths**2, 1e-18), 0.0, 1.0)
    distance = np.linalg.norm(points[:-1] + along[:, None] * edges - position, axis=1)
    k = int(np.argmin(distance))
    return float(s[k] + along[k] * lengths[k]), float(distance[k]), s


def joined_path(path_points, position, beside: float = JOIN_BESIDE, ahead: float = JOIN_AHEAD) -> np.ndarray:
    """The xy path (M, 2) for feet centred at ``position``: ``path_points`` as they are when the feet stand within
    ``beside`` of them; the gap to the start first when the feet stand short of the start; else a leg onto the
    path ``ahead`` past its point nearest to the feet.

    A few cm off, the footstep planner absorbs the offset (it sets a foot outward or draws it in). Farther beside
    the path, its first foothold is out of the feet's reach: a mission's biped stood 0.16 m beside a segment
    planned from an older pose, and a walk spliced onto a path turned by 30 deg at 0.30 m/s had its feet 0.16 m
    off it. A 1 cm gap to the start is not joined either: that leg sets the smoothed path's first heading (seen:
    90 deg off the segment), and a robot past the start that joined it would double back under its feet.
    """
    if isinstance(path_points, SmoothPath):
        return path_points
    points, position = np.asarray(path_points, float), np.asarray(position, float)[:2]
    if points.size == 0 or not (np.isfinite(points).all() and np.isfinite(position).all()):
        return path_points  # the footstep planner refuses it with its code (INVALID_INPUT)
    points = np.atleast_2d(points)[:, :2]
    if len(points) < 2:
        return points
    s_near, off, s = _nearest_on(points, position)
    if off < beside:
        return points
    if np.dot(position - points[0], points[1] - points[0]) < 0.0:
        return np.vstack([position, points])
    join = min(s_near + ahead, float(s[-1]))
    at_join = np.array([np.interp(join, s, points[:, j]) for j in range(2)])
    return np.vstack([position, at_join, points[s > join + 1e-9]])


def route_ahead(route, position, horizon: float, behind: float, from_s: float = 0.0):
    """The part of the polyline ``route`` (N, 2) to walk next from ``position``: (points, s_start, s_end, length).

    From ``behind`` before the route's point nearest to ``position`` (searched from arc length ``from_s`` on, so a
    route that comes back near itself is not taken up where it returns) to ``horizon`` after it, or to its end
    when that is nearer; ``route`` itself, whole, when its rest fits the horizon or ``horizon`` is 0. ``s_start``
    and ``s_end`` are the arc lengths of the part's ends along ``route``, ``length`` the route's.

    A walk is planned over the part only, and extended as it goes (core.walk_sequencer): planning and splicing
    cost time and memory in proportion to the path (a 137 m search route: 4.3 s and 90 000 samples per plan).
    """
    points = np.atleast_2d(np.asarray(route, float))[:, :2]
    s = _arc_lengths(points)
    length = float(s[-1])
    if len(points) < 2 or horizon <= 0.0:
        return points, 0.0, length, length
    s_near = route_progress(points, position, from_s)
    if length - s_near <= horizon:
        return points, 0.0, length, length
    s_start, s_end = max(0.0, s_near - behind), s_near + horizon
    return _polyline_between(points, s, s_start, s_end), s_start, s_end, length


def route_progress(route, position, from_s: float = 0.0) -> float:
    """Arc length along ``route`` of its point nearest to ``position``, searched from ``from_s`` on."""
    points = np.atleast_2d(np.asarray(route, float))[:, :2]
    s = _arc_lengths(points)
    if len(points) < 2:
        return 0.0
    from_s = float(np.clip(from_s, 0.0, s[-1]))
    return from_s + _nearest_on(_polyline_between(points, s, from_s, float(s[-1])), np.asarray(position, float)[:2])[0]


def _arc_lengths(points: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def _polyline_between(points: np.ndarray, s: np.ndarray, a: float, b: float) -> np.ndarray:
    """The polyline ``points`` (cumulative arc length ``s``) from arc length ``a`` to ``b``: its vertices inside,
    its ends interpolated."""

    def at(x):
        return np.array([np.interp(x, s, points[:, j]) for j in range(2)])

    inside = points[(s > a + 1e-9) & (s < b - 1e-9)]
    return np.vstack([at(a), inside, at(b)])


def heading_near(path_points, position, ahead: float = 0.3) -> float:
    """Heading (rad) of the polyline ``path_points`` (N, 2|3) from its point nearest to ``position`` to the point
    ``ahead`` further along it (or its end)."""
    points = np.atleast_2d(np.asarray(path_points, float))[:, :2]
    if len(points) < 2:
        return 0.0
    s_near, _, s = _nearest_on(points, np.asarray(position, float)[:2])
    if s[-1] <= 0.0:
        return 0.0
    at = [np.array([np.interp(x, s, points[:, j]) for j in range(2)]) for x in (s_near, min(s_near + ahead, s[-1]))]
    direction = at[1] - at[0]
    if np.linalg.norm(direction) < 1e-9:  # nearest at the end: the last edge's heading
        direction = points[-1] - points[np.flatnonzero(np.diff(s) > 0)[-1]]
    return float(np.arctan2(direction[1], direction[0]))


def plan_walk(
    model: WalkingModel, path_points, start_feet=None, t0: float = 0.0, facing: float = 0.0
) -> WalkingPattern:
    """Plan a walk along ``path_points`` (N, 2|3) from standing to standing, the body turned ``facing`` (rad) from
    the path's heading (pi: backward; footsteps.plan_footholds).

    ``start_feet`` = (left, right) current footholds (from odometry they may
    stand a few cm off the path's start and face any way); by default the
    robot stands at the path's start facing along it; feet beside the path
    join it first (joined_path). Raises ``FootstepPlanningError`` (a
    RuntimeError with a ``code``) when no walk can be planned.
    """
    p = model.params
    if start_feet is not None:
        path_points = joined_path(path_points, 0.5 * (start_feet[0].position + start_feet[1].position))
    path = _walk_path(model, path_points)
    if start_feet is None:
        start_feet = standing_feet(
            path.point_at(0.0)[:2], float(path.heading_at(0.0)) + facing, p.footsteps.foot_spacing, model.ground
        )
    left, right = start_feet
    footholds = plan_footholds(
        path,
        left,
        right,
        p.footsteps,
        model.robot,
        model.ground,
        start_s=path.project(0.5 * (left.position + right.position)),
        facing=facing,
    )
    timeline = build_timeline(footholds, p.gait, t0)
    t = _times(t0, timeline.duration, p.dt)
    start = LipmState.at_rest(0.5 * (sole_centre(left, model.robot) + sole_centre(right, model.robot)))
    return _pattern_from(model, path, footholds, timeline, t, start, facing=facing)


def _feet_after_commit(pattern: WalkingPattern, k: int):
    """({side: Foothold}, committed steps): where the feet will be once the step in progress at sample k (or
    about to start) has landed; every step when k lies past the last one."""
    steps = pattern.timeline.steps
    i = int(pattern.gait.step_index[k])
    committed = steps[: max(i, 0) + 1] if i < len(steps) else steps
    feet = {f.side: f for f in pattern.timeline.start_feet}
    for step in committed:
        feet[step.swing_to.side] = step.swing_to
    return feet, committed


#: A walk stopped early ends on a path this long (m), from between the feet it has committed to.
STOP_PATH = 0.02


def stop_walk(model: WalkingModel, pattern: WalkingPattern, t_stop: float) -> WalkingPattern:
    """End ``pattern`` early, standing, with the fewest steps: spliced at ``t_stop`` (as replan_walk) onto a
    STOP_PATH path that starts between the feet left by the step in progress and points their way.

    Starting from the feet, not the CoM (which lags them), keeps every new foothold ahead of the stance
    foot, so the stop never steps back.
    """
    feet, _ = _feet_after_commit(pattern, pattern.index_at(t_stop))
    left, right = feet["left"], feet["right"]
    middle = 0.5 * (left.position[:2] + right.position[:2])
    heading = float(left.yaw + 0.5 * wrap_angle(right.yaw - left.yaw)) - pattern.facing  # the path's, not the body's
    return replan_walk(
        model, pattern, np.array([middle, middle + STOP_PATH * np.array([np.cos(heading), np.sin(heading)])]), t_stop
    )


def replan_walk(
    model: WalkingModel, pattern: WalkingPattern, path_points, t_replan: float, history: float | None = None
) -> WalkingPattern:
    """Splice a walk along a new path onto ``pattern`` at ``t_replan`` without a jump, facing as ``pattern`` does.

    Samples before ``t_replan`` are kept: all of them, or with ``history`` (s) those of the last ``history``
    before it (a walk extended again and again must not grow with all it has walked; its timeline and
    footholds are kept whole, they are a few numbers a step). The step in progress (or about to
    start) is kept, new footholds start from the feet it leaves, and the
    preview tracker resumes from its own state at the splice, so the CoM, and
    with it q, stays continuous with continuous velocity and acceleration.
    Feet beside the new path join it first (joined_path). Raises
    ``FootstepPlanningError`` as plan_walk does.
    """
    p = model.params
    k_r = pattern.index_at(t_replan)
    t_splice = float(pattern.t[k_r])
    steps = pattern.timeline.steps
    i = int(pattern.gait.step_index[k_r])
    feet, committed = _feet_after_commit(pattern, k_r)
    middle = 0.5 * (feet["left"].position + feet["right"].position)
    path = _walk_path(model, joined_path(path_points, middle))
    running = i < len(steps)
    new = plan_footholds(
        path,
        feet["left"],
        feet["right"],
        p.footsteps,
        model.robot,
        model.ground,
        first_swing=_other_side(committed[-1].swing_to.side) if running else None,
        start_s=path.project(middle),
        facing=pattern.facing,
    )
    if running:
        last = committed[-1]
        tail = build_timeline(new, p.gait, last.t_land, first_transfer=p.gait.double_support)
        timeline = Timeline(
            committed + tail.steps, pattern.timeline.start_feet, pattern.timeline.t0, tail.duration, tail.t_end_transfer
        )
        footholds = pattern.footholds[: len(committed) + 2] + new[2:]
    else:
        timeline = build_timeline(new, p.gait, t_splice)
        footholds = new
    t = _times(t_splice, timeline.duration, p.dt)
    kept = {"keep": pattern, "k_keep": k_r, "facing": pattern.facing}
    kept["k_from"] = 0 if history is None else max(0, k_r - int(round(history / p.dt)))
    return _pattern_from(model, path, footholds, timeline, t, pattern.lipm.state(k_r), **kept)


def move_landing(
    model: WalkingModel, pattern: WalkingPattern, t_move: float, landing: Foothold, carried=(0.0, 0.0)
) -> WalkingPattern:
    """``pattern`` with the step in swing at ``t_move`` landing on ``landing`` instead (step adjustment).

    The swing foot moves over from ``t_move`` to its landing (gait.Step.planned_to); every later foothold moves
    by ``carried`` (xy, m), the timing stays. A push back that costs the walk ground carries the move along the
    rest of it, since no later step is long enough to catch up; sideways a carry of zero sends the next step back
    to the path. (Replanning the footholds from the moved foot would start them from standing: a half step that
    breaks the rhythm.) The tracker resumes at the splice as in replan_walk, so the reference stays continuous.
    Raises ``ValueError`` when no step is in swing at ``t_move`` or its landing was moved already.
    """
    k = pattern.index_at(t_move)
    steps = pattern.timeline.steps
    i = int(pattern.gait.step_index[k])
    t_splice = float(pattern.t[k])
    if not (0 <= i < len(steps) and steps[i].t_lift <= t_splice < steps[i].t_land):
        raise ValueError(f"no step is in swing at t = {t_move:.3f} s")
    if steps[i].planned_to is not None:
        raise ValueError(f"the landing of step {i} was moved already")
    shift = np.asarray(carried, float)
    footholds = (
        list(pattern.footholds[: i + 2])
        + [landing]
        + [
            make_foothold(f.side, f.position[:2] + shift, f.yaw, f.path_s, model.ground)
            for f in pattern.footholds[i + 3 :]
        ]
    )
    moved = [replace(steps[i], planned_to=steps[i].swing_to, moved_at=t_splice)] + list(steps[i + 1 :])
    timeline = replace(pattern.timeline, steps=list(steps[:i]) + _stepped_onto(moved, footholds, i))
    t = _times(t_splice, timeline.duration, model.params.dt)
    return _pattern_from(
        model,
        pattern.path,
        footholds,
        timeline,
        t,
        pattern.lipm.state(k),
        keep=pattern,
        k_keep=k,
        facing=pattern.facing,
    )


def _stepped_onto(steps, footholds: list[Foothold], first: int) -> list:
    """``steps`` (the timeline's from index ``first`` on) re-pointed at ``footholds`` (the pattern's list: the two
    start feet, then step j's landing at j + 2): each step's landing, stance and swing foot are the footholds
    placed last before it, the times kept."""
    placed = {}
    for foot in footholds[: first + 2]:
        placed[foot.side] = foot
    out = []
    for j, step in enumerate(steps, start=first):
        target = footholds[j + 2]
        out.append(
            replace(step, swing_from=placed[target.side], swing_to=target, stance=placed[_other_side(target.side)])
        )
        placed[target.side] = target
    return out


def _other_side(side: str) -> str:
    return "right" if side == "left" else "left"
