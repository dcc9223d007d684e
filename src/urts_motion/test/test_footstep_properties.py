"""Footstep planning on any path the path planner returns (issue 10, item 4).

The property: a path from urts_planning's OMPL planner (occupancy grid inflated by the robot radius), walked
from feet as odometry gives them, gets footholds that reach the path's end, with every step safe and within
the stride and yaw limits; a failure may only be a ``FootstepPlanningError`` with a code. 200 random cases:
a random box map of the area's size, a start next to the area's edge, next to an obstacle or anywhere, a plan
to a near or far goal or a route out to a waypoint and back (its corners go up to 180 deg), and the feet up to
5 cm from the path's start in any direction (behind it too), facing any way. ``plan_footholds`` runs on all of
them, ``plan_walk`` on every fifth and ``replan_walk`` on a few of those.

Seeded numpy rather than hypothesis: a case costs a map, an OMPL solve and a plan, too much to shrink. OMPL's
own sampling is seeded once per process, when no planner has run yet; in a full-suite run it may not be, so
a failure's message carries the path's points and the feet, which replay it through ``plan_footholds``.

The named tests below reproduce the two failures of the integrated run near biped_3's spawn and their causes
(docs/motion.md, "Footstep planning robustness").
"""

from dataclasses import dataclass, replace

import numpy as np
import ompl.util as ou
import pytest
from scipy import ndimage

from urts_common.robots import BipedParams
from urts_motion.core.footsteps import (
    SIDES,
    FootstepErrorCode,
    FootstepParams,
    FootstepPlanningError,
    plan_footholds,
    relative_pose,
    step_is_safe,
    wrap_angle,
)
from urts_motion.core.path_smoothing import smooth_path
from urts_motion.core.walking import plan_walk, replan_walk, standing_feet
from urts_planning.core.occupancy import random_box_map
from urts_planning.core.paths import resample, with_headings
from urts_planning.core.planner import GridPlanner, PlannerConfig

ROBOT = BipedParams()
PARAMS = FootstepParams()
#: The path planner as the path_planner node runs it (robot radius 0.25 m, poses every 0.1 m).
PLANNER = PlannerConfig(robot_radius=0.25, timeout=1.0, path_resolution=0.1)
CASES = 200
SEED = 20261218
#: Odometry's feet: up to this far (m) from the path's start, any direction.
START_OFFSET = 0.05
#: The end: the middle of the last two footholds this close to the path's end (m), both facing its heading (rad).
END_POSITION, END_YAW = 0.02, 1e-3


@dataclass
class Case:
    seed: int
    kind: str
    planner: GridPlanner
    points: np.ndarray  # (N, 2) the OMPL path
    centre: np.ndarray  # (2,) between the start feet
    yaw: float  # of the start feet

    def feet(self):
        return standing_feet(self.centre, self.yaw, PARAMS.foot_spacing)

    def replay(self) -> str:
        """What rebuilds the case without OMPL."""
        return (
            f"seed {self.seed} ({self.kind}): points={np.round(self.points, 4).tolist()}, "
            f"centre={np.round(self.centre, 5).tolist()}, yaw={self.yaw:.5f}"
        )


def _seed_ompl(seed: int) -> None:
    """Seed OMPL's sampling (takes effect only before any planner has run in this process; quiet otherwise)."""
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed)
    ou.setLogLevel(ou.LOG_WARN)


def _cell(planner: GridPlanner, rng, near: str, around=None, radius=np.inf):
    """A valid cell centre next to the area's edge, next to an obstacle, or anywhere; within ``radius`` of
    ``around`` and in its connected part of C_free when given."""
    validity = planner.validity
    xs, ys = validity.grid.cell_centres()
    valid = validity.valid_mask
    x0, x1, y0, y1 = validity.grid.bounds
    border = np.minimum.reduce([xs - x0, x1 - xs, ys - y0, y1 - ys])
    if near == "edge":  # the ring of valid cells closest to the border, like biped_3's spawn
        wanted = valid & (border < border[valid].min() + 0.15)
    elif near == "obstacle":  # within two cells of the inflated obstacles (not the border's)
        wanted = valid & ndimage.binary_dilation(~valid & (border > 0.6), iterations=2)
    else:
        wanted = valid
    if around is not None:
        d = np.hypot(xs - around[0], ys - around[1])
        wanted &= (validity.components == validity.component_of(around)) & (d > 0.05) & (d < radius)
    if not wanted.any():
        return None
    i = rng.choice(np.flatnonzero(wanted.ravel()))
    return np.array([xs.ravel()[i], ys.ravel()[i]])


def random_case(seed: int):
    """One case, or None where the draw gives no path (no reachable goal, or the planner's error)."""
    rng = np.random.default_rng(seed)
    grid = random_box_map(20.0, 0.1, rng.uniform(0.03, 0.2), rng, box_range_m=(0.4, 2.5))
    planner = GridPlanner.for_map(grid, PLANNER)
    near = str(rng.choice(["edge", "obstacle", "any"]))
    start = _cell(planner, rng, near)
    kind = str(rng.choice(["plan", "plan", "short", "route"]))
    if start is None:
        return None
    if kind == "route":  # out to a waypoint and back toward the start: corners up to 180 deg
        waypoint, goal = _cell(planner, rng, "any", start, 4.0), _cell(planner, rng, "any", start, 1.5)
        result = planner.plan_route(start, [waypoint, goal]) if waypoint is not None and goal is not None else None
    else:
        goal = _cell(planner, rng, "any", start, 0.4 if kind == "short" else np.inf)
        result = planner.plan(start, goal) if goal is not None else None
    if result is None or not result.ok or len(result.poses) < 2:
        return None
    points = result.poses[:, :2]
    angle = rng.uniform(-np.pi, np.pi)
    offset = START_OFFSET * np.sqrt(rng.uniform()) * np.array([np.cos(angle), np.sin(angle)])
    yaw = float(rng.uniform(-np.pi, np.pi))
    return Case(seed, f"{kind}, start near {near}", planner, points, points[0] + offset, yaw)


@pytest.fixture(scope="module")
def cases():
    _seed_ompl(SEED)
    found, seed = [], SEED
    while len(found) < CASES:
        case = random_case(seed)
        seed += 1
        if case is not None:
            found.append(case)
    return found


def plan_problems(path, placed, start_feet=None):
    """What is wrong with ``placed`` (plan_footholds' list) as a plan along ``path``; empty if nothing."""
    problems = []
    if start_feet is not None and {id(placed[0]), id(placed[1])} != {id(foot) for foot in start_feet}:
        problems.append("does not start from the start feet")
    sequence = [placed[0]] + placed[2:]  # each step lands beside the previous foothold of the other foot
    for k, (stance, foot) in enumerate(zip(sequence, sequence[1:])):
        dx, dy, dyaw = relative_pose(stance, foot)
        sign = SIDES[foot.side]
        if foot.side == stance.side:
            problems.append(f"step {k}: the feet do not alternate")
        if not step_is_safe(stance, foot, PARAMS, ROBOT):
            problems.append(f"step {k}: unsafe (dy {sign * dy:.3f} m)")
        if abs(dx) > PARAMS.max_stride + 1e-9:
            problems.append(f"step {k}: stride {dx:.3f} m")
        if sign * dy > PARAMS.foot_spacing + PARAMS.max_lateral_push + 1e-9:
            problems.append(f"step {k}: {sign * dy:.3f} m wide")
        if not -PARAMS.max_yaw_close - 1e-9 <= sign * dyaw <= PARAMS.max_yaw_open + 1e-9:
            problems.append(f"step {k}: turns {sign * dyaw:.3f} rad")
    last, other = placed[-1], placed[-2]
    end, heading = path.point_at(path.length)[:2], float(path.heading_at(path.length))
    miss = float(np.linalg.norm(0.5 * (last.position + other.position)[:2] - end))
    if miss > END_POSITION:
        problems.append(f"ends {miss:.3f} m from the path's end")
    if max(abs(float(wrap_angle(f.yaw - heading))) for f in (last, other)) > END_YAW:
        problems.append("does not end facing the path's final heading")
    dx, dy, _ = relative_pose(other, last)
    if abs(dx) > END_POSITION or abs(abs(dy) - PARAMS.foot_spacing) > END_POSITION:
        problems.append(f"last two feet not side by side (dx {dx:.3f}, dy {dy:.3f})")
    return problems


def _start_s(path, left, right) -> float:
    """Where plan_walk and replan_walk start the footholds: the path's point nearest the feet's centre."""
    return path.project(0.5 * (left.position + right.position))


def footholds_problems(case: Case):
    path = smooth_path(case.points, 10)
    left, right = case.feet()
    try:
        placed = plan_footholds(path, left, right, PARAMS, ROBOT, start_s=_start_s(path, left, right))
    except FootstepPlanningError as exc:
        return [f"{exc.code.name}: {exc}"]
    except Exception as exc:  # noqa: BLE001 - the property: no other error type
        return [f"untyped {type(exc).__name__}: {exc}"]
    return plan_problems(path, placed, (left, right))


def test_every_ompl_path_gets_footholds_to_its_end(cases):
    failed = {case.replay(): problems[:3] for case in cases if (problems := footholds_problems(case))}
    listed = "\n".join(f"{k}\n  {v}" for k, v in list(failed.items())[:5])
    assert not failed, f"{len(failed)} of {len(cases)} cases failed:\n{listed}"


def test_the_cases_cover_edges_obstacles_corners_and_short_paths(cases):
    """The draw is what the property claims: starts at the edge and by obstacles, sharp corners, short paths."""
    kinds = " ".join(case.kind for case in cases)
    assert kinds.count("near edge") >= 40 and kinds.count("near obstacle") >= 40

    def sharpest(points):
        heading = np.arctan2(*np.diff(points, axis=0)[:, ::-1].T)
        return np.degrees(np.abs(wrap_angle(np.diff(heading))).max()) if len(points) > 2 else 0.0

    corners = np.array([sharpest(case.points) for case in cases])
    lengths = np.array([smooth_path(case.points, 10).length for case in cases])
    assert (corners > 90).sum() >= 20 and (corners > 150).sum() >= 5
    assert (lengths < 0.3).sum() >= 20 and (lengths > 8.0).sum() >= 10


def test_plan_walk_and_replan_walk_on_a_subset(cases, walking_model):
    """plan_walk from the odometry feet on every fifth case; on every fourth of those, replan_walk mid-walk onto
    a second OMPL path from where the CoM is then (as the behaviour layer plans it) to another goal. A path that
    leaves more than the sequencer's ``splice_turn`` off the walk's heading is never spliced in a run (the walk is
    stopped and the path walked from standing), so there a typed refusal is as good as a plan."""
    from urts_motion.core.walk_sequencer import SequencerParams, heading_near

    failed, replans = {}, 0
    for i, case in enumerate(cases[::5]):
        try:
            feet = case.feet()
            walk = plan_walk(walking_model, case.points, start_feet=feet)
            problems = plan_problems(walk.path, walk.footholds, feet)
            problems += [] if walk.ik.ok else [f"IK: {walk.ik.problems()}"]
            if i % 4 == 0 and not problems and len(walk.timeline.steps) > 4:
                t = walk.timeline.steps[len(walk.timeline.steps) // 2].t_lift + 0.05  # mid-swing
                here = walk.com[walk.index_at(t), :2]
                rng = np.random.default_rng(case.seed)
                goal = _cell(case.planner, rng, "any", here)
                result = case.planner.plan(here, goal) if goal is not None else None
                if result is not None and result.ok and len(result.poses) > 1:
                    k = walk.index_at(t)
                    turn = abs(wrap_angle(heading_near(result.poses[:, :2], walk.pelvis[k, :2]) - walk.pelvis_yaw[k]))
                    replans += 1
                    try:
                        new = replan_walk(walking_model, walk, result.poses[:, :2], t)
                        problems += [f"replan: {p}" for p in plan_problems(new.path, new.footholds)]
                    except FootstepPlanningError:
                        if turn <= SequencerParams().splice_turn:
                            raise
        except FootstepPlanningError as exc:
            problems = [f"{exc.code.name}: {exc}"]
        if problems:
            failed[case.replay()] = problems[:3]
    assert not failed, f"{len(failed)} failed:\n" + "\n".join(f"{k}\n  {v}" for k, v in failed.items())
    assert replans >= 5


# --- The integrated run's two failures and their causes. Every case of the next three tests failed before the
# fix; of the turns in place, 3 of the 12 headings did.

BIPED_3 = np.array([1.5, 3.0])  # its spawn; it faces north (yaw pi / 2)


def _footholds(points, centre, yaw, params=PARAMS):
    path = smooth_path(with_headings(resample(np.asarray(points, float), 0.1))[:, :2], 10)  # as the planner gives it
    left, right = standing_feet(centre, yaw, params.foot_spacing)
    return path, plan_footholds(path, left, right, params, ROBOT, start_s=_start_s(path, left, right))


@pytest.mark.parametrize(
    "east, along, dyaw", [(0.02, 0.015, 0.05), (-0.02, 0.015, -0.05), (0.05, 0.0, 0.3), (-0.04, -0.03, -0.3)]
)
def test_feet_standing_beside_the_path_start_get_a_first_step(east, along, dyaw):
    """'no safe foothold for the right foot at s = 0.015 m': the robot stands 2 cm right of its path north from
    the spawn, 1.5 cm along it, its odometry yaw 0.05 rad left of the path, so the right foot swings first. Its
    envelope point lies 8 cm from the left (stance) foot, which stands 2 cm off its own envelope toward it:
    the soles would be 5 mm apart (10 mm needed), and neither a shorter step nor less turn moves the point
    sideways. The foot is now set outward beside the stance foot."""
    path, placed = _footholds([BIPED_3, BIPED_3 + [0.0, 8.2]], BIPED_3 + [east, along], np.pi / 2 + dyaw)
    assert not plan_problems(path, placed)


@pytest.mark.parametrize("steps", [10, 30, 90, 110])
def test_a_path_a_whole_number_of_steps_long_is_finished(steps):
    """'did not reach the end of the ... path in 400 steps', cause 2: 10 steps of 0.09 m sum to 1e-16 m short of
    a 0.9 m path, and an advance below 0.1 mm was dropped (taken for "turn first"), so the last 1e-16 m was never
    walked and the same two footholds repeated until the cap (any start from which the path is a whole number
    of steps long, in about half the cases by float rounding)."""
    length = round(steps * PARAMS.step_length, 9)  # as written in decimal, like 0.9
    path, placed = _footholds([[0.0, 0.0], [length, 0.0]], [0.0, 0.0], 0.0)
    assert not plan_problems(path, placed)
    assert len(placed) - 2 == steps + 1


@pytest.mark.parametrize("back", [[0.0, 0.0], [0.2, 0.1], [0.5, 0.02]])
def test_a_path_that_doubles_back_is_walked_to_its_end(back):
    """'did not reach the end', cause 1 (docs/motion.md): OMPL paths double back on a spur (an 8.2 m plan
    drawn while hunting turned by 172 deg at s = 3.85 m), and the spline turns there within a fraction of a
    millimetre. The heading a tenth of a millimetre ahead was out of reach, so the step turned toward the
    heading where the body stood, which it already had: the same two footholds until the cap. It now steps
    past the kink and turns."""
    path, placed = _footholds([[0.0, 0.0], [1.0, 0.0], back], [0.0, 0.0], 0.0)
    assert not plan_problems(path, placed)


@pytest.mark.parametrize("heading_deg", range(-180, 180, 30))
def test_turning_in_place_from_odometry_feet(heading_deg):
    """The motion planner's turn in place: a 5 cm path in the target heading from where odometry puts the robot,
    the feet a few cm off it and facing the old way."""
    heading = np.radians(heading_deg)
    centre = np.array([0.03, -0.02])
    path = smooth_path(np.array([[0.0, 0.0], [0.05 * np.cos(heading), 0.05 * np.sin(heading)]]), 10)
    left, right = standing_feet(centre, 0.4, PARAMS.foot_spacing)
    placed = plan_footholds(path, left, right, PARAMS, ROBOT, start_s=path.project(centre))
    assert not plan_problems(path, placed)


# --- Typed errors ---------------------------------------------------------------------------------------------


def test_feet_far_off_the_path_raise_no_safe_foothold():
    path = smooth_path(np.array([[0.0, 0.0], [2.0, 0.0]]), 10)
    left, right = standing_feet([0.0, 0.3], 0.0, PARAMS.foot_spacing)  # 30 cm left of it: the right foot would cross
    with pytest.raises(FootstepPlanningError) as info:
        plan_footholds(path, left, right, PARAMS, ROBOT, first_swing="left")
    assert info.value.code == FootstepErrorCode.NO_SAFE_FOOTHOLD and "NO_SAFE_FOOTHOLD" in str(info.value)
    assert isinstance(info.value, RuntimeError)  # callers that caught the bare RuntimeError still do


def test_a_step_cap_too_small_raises_step_limit():
    path = smooth_path(np.array([[0.0, 0.0], [0.3, 0.0]]), 10)
    left, right = standing_feet([0.0, 0.0], np.pi, PARAMS.foot_spacing)  # must turn round first: ~14 steps
    with pytest.raises(FootstepPlanningError) as info:
        plan_footholds(path, left, right, replace(PARAMS, max_steps=8), ROBOT)
    assert info.value.code == FootstepErrorCode.STEP_LIMIT


def test_invalid_odometry_or_an_empty_path_raise_invalid_input(walking_model):
    path = smooth_path(np.array([[0.0, 0.0], [2.0, 0.0]]), 10)
    left, right = standing_feet([np.nan, 0.0], 0.0, PARAMS.foot_spacing)
    with pytest.raises(FootstepPlanningError) as info:
        plan_footholds(path, left, right, PARAMS, ROBOT)
    assert info.value.code == FootstepErrorCode.INVALID_INPUT
    with pytest.raises(FootstepPlanningError) as info:
        plan_walk(walking_model, np.zeros((0, 2)))
    assert info.value.code == FootstepErrorCode.INVALID_INPUT
