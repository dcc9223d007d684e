"""OMPL path planning on an occupancy grid (paper Section II.B).

The black box of Section II.B: inputs q_start, q_goal and the configuration
space C (the inflated grid); output the waypoint sequence (sigma_n) of
eq. (1). Sampling-based roadmap planners from OMPL do the search (RRTConnect
by default; RRT, RRTstar and PRM by name), in R2 (default: the footprint is a
disc, so yaw never changes validity) or SE2. The solution is simplified by
OMPL, checked again, and resampled at a fixed spacing.

Reproducible: a query's path is a function of the map, start, goal, planner
and ``PlannerConfig.seed``, not of the CPU's speed nor of the queries asked
before it (RRTConnect, RRT, and RRTstar within its timeout; PRM is not: see
``GridPlanner``). OMPL draws the seed of every random generator it creates
from one process-global seed generator; each query re-seeds that generator
with a seed derived from the config's seed and the query
(``query_seed``), then creates everything that samples (the SimpleSetup,
whose setup makes the path simplifier, and the planner, whose solve makes
the state sampler) afresh. Simplification stops on a count of steps, not on
a wall clock. docs/planning.md, "Reproducible plans".

Failures come back as a ``PlanError`` in the result, never as an exception:
checks that need no search (map, bounds, occupied start or goal, start and
goal in different connected components of C_free) answer at once, and the
search itself is bounded by ``timeout``.
"""

from __future__ import annotations

import atexit
import hashlib
import os
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from urts_common.parameters import Range, parameter

from .errors import PlanError
from .occupancy import OccupancyGridMap
from .paths import path_length, resample, with_headings
from .validity import Disc, GridValidity

PLANNER_IDS = ("RRTConnect", "RRT", "RRTstar", "PRM")
SPACES = ("R2", "SE2")


def _hide_nanobind_exit_report() -> None:
    """nanobind lists 'leaked' OMPL objects on stderr at interpreter exit: noise, not an error.

    atexit handlers run before that report, so pointing fd 2 at /dev/null
    there keeps it out of user-facing output without touching stderr earlier.
    """

    def silence():
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 2)
        except OSError:
            pass

    atexit.register(silence)


def _import_ompl():
    import ompl.base as ob
    import ompl.geometric as og
    import ompl.util as ou

    ou.setLogLevel(ou.LOG_WARN)
    return ob, og, ou


_hide_nanobind_exit_report()
ob, og, ou = _import_ompl()

#: OMPL's seed generator is one per process: a query holds it from its seeding to its last sample, so that two
#: planners in two threads cannot interleave their draws.
_OMPL_SEEDING = threading.Lock()


def query_seed(seed: int, planner_id: str, start: np.ndarray, goal: np.ndarray) -> int:
    """The seed of one query's random generators: a function of the config's seed and of the query alone.

    Parameters
    ----------
    seed : int
        ``PlannerConfig.seed``.
    planner_id : str
        The OMPL planner of the query.
    start, goal : numpy.ndarray
        The query's endpoints, as given (x, y[, yaw]).

    Returns
    -------
    int
        In [1, 2**31 - 1]: OMPL refuses 0, and 31 bits pass every binding's integer type.
    """
    digest = hashlib.blake2b(f"{seed}/{planner_id}".encode(), digest_size=8)
    for point in (start, goal):
        digest.update(b"/" + np.asarray(point, dtype=float).tobytes())
    return 1 + int.from_bytes(digest.digest(), "little") % (2**31 - 1)


def _seed_ompl(seed: int) -> None:
    """Re-seed OMPL's process-global seed generator: every random generator created after this draws from ``seed``.

    OMPL logs an error when the generator is re-seeded after its first draw, because the generators that exist
    already keep their state; a query makes all of its own afterwards, so the message is silenced.
    """
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(seed)
    finally:
        ou.setLogLevel(level)


class _StepBudget:
    """An OMPL termination condition's function that says stop after ``steps`` evaluations.

    RRTstar evaluates its condition once per iteration and the path simplifier between its steps (shortcuts,
    smoothing, vertex reductions), in the calling thread when the condition has no period: a budget in
    evaluations does the same work on any CPU, where a wall-clock budget does more on a fast one.
    """

    def __init__(self, steps: int):
        self.left = steps

    def __call__(self) -> bool:
        self.left -= 1
        return self.left < 0


@dataclass(frozen=True)
class PlannerConfig:
    """The planner's settings; the documented fields are the path_planner node's parameters."""

    planner_id: str = parameter("RRTConnect", "Default OMPL planner: RRTConnect | RRT | RRTstar | PRM")
    space: str = parameter("R2", "OMPL state space: R2 | SE2 (the footprint is a disc, so yaw never changes validity)")
    timeout: float = parameter(
        1.0,
        "Wall-clock bound of one OMPL solve, s (RRTConnect, RRT and PRM stop at their first path, RRTstar after "
        "rrtstar_iterations)",
    )
    robot_radius: float = parameter(0.25, "Disc enclosing the biped's footprint, m")
    path_resolution: float = parameter(0.1, "Spacing of the output poses, m")
    seed: int = parameter(
        0,
        "Seed of the sampling planners: a path is a function of map, start, goal, planner and seed "
        "(with scenario_file: the scenario's seed)",
        Range(0, 2**63 - 1, integer=True),
    )
    rrtstar_iterations: int = parameter(
        1000,
        "RRTstar's budget, iterations: counted, so that its path does not depend on the CPU's speed "
        "(timeout still bounds it)",
        Range(1, 10**7, integer=True),
    )
    # Evaluations of the simplifier's termination condition (between its steps): it converges in under 100 on the
    # default and the benchmark maps, so this bounds a pathological path only; 0: no simplification.
    simplify_steps: int = 1000
    range: float = 0.0  # m, planner step (0: OMPL's default, a fifth of the map's extent)

    def with_scenario(self, scenario) -> PlannerConfig:
        """These settings with a scenario's (urts_common.scenario.Scenario) seed: every biped of a mission plans
        with it (their queries differ, so their samples do too)."""
        return replace(self, seed=scenario.seed)


@dataclass
class PlanResult:
    """Poses (N, 3) = x, y, yaw in the map frame; empty on failure."""

    error: PlanError
    message: str = ""
    poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    planning_time: float = 0.0
    skipped: tuple = ()  # indices of route waypoints left out (plan_route only)

    @property
    def ok(self) -> bool:
        return self.error == PlanError.NONE

    @property
    def length(self) -> float:
        return path_length(self.poses)


class _SegmentValidator(ob.MotionValidator):
    """OMPL motion validator that checks a whole edge with one vectorised lookup."""

    def __init__(self, si, validity: GridValidity):
        super().__init__(si)
        self._validity = validity

    def checkMotion(self, a, b, *unused_last_valid):
        return self._validity.segment_valid((a[0], a[1]), (b[0], b[1]))


class _SE2SegmentValidator(_SegmentValidator):
    def checkMotion(self, a, b, *unused_last_valid):
        return self._validity.segment_valid((a.getX(), a.getY()), (b.getX(), b.getY()))


class GridPlanner:
    """One map, one robot: plans any number of queries.

    Every query but PRM's gets a new OMPL SimpleSetup and planner, made after its seeding (``query_seed``), so
    that its answer does not depend on the queries before it. PRM keeps its roadmap between queries on the map
    (the multi-query planner): its answer depends on the roadmap so far, and on timing even in a fresh process
    (OMPL's PRM grows the roadmap until a second thread, polling every millisecond, finds a path), so PRM is
    not reproducible.
    """

    def __init__(self, validity: GridValidity, config: PlannerConfig = PlannerConfig()):
        if config.space not in SPACES:
            raise ValueError(f"space must be one of {SPACES}, got {config.space!r}")
        self.validity = validity
        self.config = config
        self._ompl_space = None  # (space information, state space), made on the first search
        self._roadmap = None  # PRM's planner, kept between queries
        self._keep_alive = []  # OMPL holds raw pointers to these Python objects

    @classmethod
    def for_map(
        cls, grid: OccupancyGridMap, config: PlannerConfig = PlannerConfig(), discs: Sequence[Disc] = ()
    ) -> GridPlanner:
        return cls(GridValidity(grid, config.robot_radius, discs), config)

    # ----------------------------------------------------------------- OMPL
    def _space_information(self):
        """(SpaceInformation, state space) of this map and robot: made once, shared by every query's setup."""
        if self._ompl_space is not None:
            return self._ompl_space
        x0, x1, y0, y1 = self.validity.grid.bounds
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, x0)
        bounds.setHigh(0, x1)
        bounds.setLow(1, y0)
        bounds.setHigh(1, y1)
        if self.config.space == "SE2":
            space = ob.SE2StateSpace()
        else:
            space = ob.RealVectorStateSpace(2)
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        validity = self.validity
        if self.config.space == "SE2":
            si.setStateValidityChecker(lambda s: validity.point_valid(s.getX(), s.getY()))
        else:
            si.setStateValidityChecker(lambda s: validity.point_valid(s[0], s[1]))
        motion = _SegmentValidator(si, validity) if self.config.space == "R2" else _SE2SegmentValidator(si, validity)
        si.setMotionValidator(motion)
        si.setup()
        self._keep_alive += [space, motion]
        self._ompl_space = (si, space)
        return self._ompl_space

    def _planner(self, planner_id: str, si):
        """The query's planner: a new one (its random generators drawn from this query's seed), PRM's kept one."""
        if planner_id == "PRM" and self._roadmap is not None:
            return self._roadmap  # a new problem definition clears its query and keeps the roadmap
        planner = getattr(og, planner_id)(si)
        if self.config.range > 0 and hasattr(planner, "setRange"):
            planner.setRange(self.config.range)
        if planner_id == "PRM":
            self._roadmap = planner
        return planner

    def _state(self, space, xy_yaw):
        state = space.allocState()
        if self.config.space == "SE2":
            state.setX(float(xy_yaw[0]))
            state.setY(float(xy_yaw[1]))
            state.setYaw(float(xy_yaw[2]) if len(xy_yaw) > 2 else 0.0)
        else:
            state[0] = float(xy_yaw[0])
            state[1] = float(xy_yaw[1])
        return state

    def _solution_points(self, ss) -> np.ndarray:
        path = ss.getSolutionPath()
        points = []
        for i in range(path.getStateCount()):
            s = path.getState(i)
            points.append((s.getX(), s.getY()) if self.config.space == "SE2" else (s[0], s[1]))
        return np.asarray(points, dtype=float)

    # -------------------------------------------------------------- queries
    def check_endpoints(self, start, goal) -> PlanResult | None:
        """The failures that need no search, or None if a search is worth starting."""
        grid, validity = self.validity.grid, self.validity
        # a NaN is outside every map; the code stays the action's (it has none for "not a number"), the text says why
        for error, name, point in (
            (PlanError.START_OUTSIDE_MAP, "start", start),
            (PlanError.GOAL_OUTSIDE_MAP, "goal", goal),
        ):
            if not np.isfinite(np.asarray(point, dtype=float)).all():
                return PlanResult(error, f"{name} {_fmt(point)} is not finite")
        if not grid.contains(np.asarray(start[:2], dtype=float)):
            return PlanResult(
                PlanError.START_OUTSIDE_MAP, f"start {_fmt(start)} is outside the map {_fmt(grid.bounds)}"
            )
        if not grid.contains(np.asarray(goal[:2], dtype=float)):
            return PlanResult(PlanError.GOAL_OUTSIDE_MAP, f"goal {_fmt(goal)} is outside the map {_fmt(grid.bounds)}")
        if not validity.point_valid(start[0], start[1]):
            return PlanResult(
                PlanError.START_OCCUPIED, f"start {_fmt(start)} is within {validity.robot_radius} m of an obstacle"
            )
        if not validity.point_valid(goal[0], goal[1]):
            return PlanResult(
                PlanError.GOAL_OCCUPIED, f"goal {_fmt(goal)} is within {validity.robot_radius} m of an obstacle"
            )
        if validity.component_of(start) != validity.component_of(goal):
            return PlanResult(
                PlanError.NO_VALID_PATH, f"no collision-free path joins start {_fmt(start)} and goal {_fmt(goal)}"
            )
        return None

    def plan(self, start, goal, planner_id: str = "", timeout: float | None = None) -> PlanResult:
        """Plan from ``start`` (x, y[, yaw]) to ``goal`` (x, y[, yaw]); never raises."""
        t0 = time.perf_counter()
        try:
            result = self._plan(
                start, goal, planner_id or self.config.planner_id, self.config.timeout if timeout is None else timeout
            )
        except Exception as exc:  # OMPL or numpy failure: an error code, never a crash
            result = PlanResult(PlanError.UNKNOWN, f"planner failed: {type(exc).__name__}: {exc}")
        result.planning_time = time.perf_counter() - t0
        return result

    def _plan(self, start, goal, planner_id: str, timeout: float) -> PlanResult:
        if planner_id not in PLANNER_IDS:
            return PlanResult(
                PlanError.INVALID_PLANNER, f"unknown planner {planner_id!r}; choose one of {', '.join(PLANNER_IDS)}"
            )
        start = np.asarray(start, dtype=float)
        goal = np.asarray(goal, dtype=float)
        failure = self.check_endpoints(start, goal)
        if failure is not None:
            return failure
        final_yaw = goal[2] if len(goal) > 2 else None
        if self.validity.segment_valid(start, goal):
            return PlanResult(PlanError.NONE, "straight line", self._finish(np.stack([start[:2], goal[:2]]), final_yaw))
        with _OMPL_SEEDING:
            return self._search(start, goal, planner_id, timeout, final_yaw)

    def _search(self, start, goal, planner_id: str, timeout: float, final_yaw) -> PlanResult:
        """The OMPL search of one query, seeded by it, and its simplification; the caller holds the seeding."""
        si, space = self._space_information()
        _seed_ompl(query_seed(self.config.seed, planner_id, start, goal))
        ss = og.SimpleSetup(si)  # its setup makes the path simplifier, from this query's seed
        ss.setPlanner(self._planner(planner_id, si))
        ss.setStartAndGoalStates(self._state(space, start), self._state(space, goal))
        bound = f"{timeout:.3f} s"
        if planner_id == "RRTstar":  # anytime: it would refine until the wall clock stops it
            budget = ob.PlannerTerminationCondition(_StepBudget(self.config.rrtstar_iterations))
            clock = ob.timedPlannerTerminationCondition(max(timeout, 0.0))
            status = ss.solve(ob.plannerOrTerminationCondition(budget, clock))
            bound = f"{self.config.rrtstar_iterations} iterations or {bound}"
        else:
            status = ss.solve(max(timeout, 0.0))
        if not ss.haveExactSolutionPath():
            return PlanResult(PlanError.TIMEOUT, f"{planner_id} found no path within {bound} ({status})")
        points = self._solution_points(ss)
        if self.config.simplify_steps > 0:
            ss.simplifySolution(ob.PlannerTerminationCondition(_StepBudget(self.config.simplify_steps)))
            simplified = self._solution_points(ss)
            # the simplifier only warns when its B-spline smoothing leaves a path it could not repair: keep the raw one
            if self.validity.polyline_valid(simplified).all():
                points = simplified
        return PlanResult(PlanError.NONE, planner_id, self._finish(points, final_yaw))

    def _finish(self, points: np.ndarray, final_yaw) -> np.ndarray:
        return with_headings(resample(points, self.config.path_resolution), final_yaw)

    def plan_route(self, start, waypoints, planner_id: str = "", timeout: float | None = None) -> PlanResult:
        """One path from ``start`` through every reachable waypoint in order (a coverage route).

        Straight legs are taken as they are; others are planned. A waypoint
        that is occupied, off the map or unreachable is skipped and listed in
        ``skipped``: a coverage route survives a map update. Fails only if no
        waypoint at all can be reached.
        """
        t0 = time.perf_counter()
        legs, skipped = [], []
        here = np.asarray(start, dtype=float)[:2]
        error, message = PlanError.NONE, ""
        for i, waypoint in enumerate(np.asarray(waypoints, dtype=float)):
            leg = self.plan(here, waypoint[:2], planner_id, timeout)
            if leg.error in (
                PlanError.START_OUTSIDE_MAP,
                PlanError.START_OCCUPIED,
                PlanError.INVALID_PLANNER,
                PlanError.UNKNOWN,
            ):
                return PlanResult(leg.error, leg.message, planning_time=time.perf_counter() - t0)
            if not leg.ok:
                skipped.append(i)
                error, message = leg.error, leg.message
                continue
            legs.append(leg.poses[:, :2] if not legs else leg.poses[1:, :2])
            here = waypoint[:2]
        if not legs:
            return PlanResult(
                error,
                f"no waypoint reachable: {message}",
                planning_time=time.perf_counter() - t0,
                skipped=tuple(skipped),
            )
        poses = with_headings(np.concatenate(legs))
        note = f"{len(skipped)} waypoint(s) skipped" if skipped else "route"
        return PlanResult(PlanError.NONE, note, poses, time.perf_counter() - t0, tuple(skipped))


def plan_path(
    grid: OccupancyGridMap | None,
    start,
    goal,
    config: PlannerConfig = PlannerConfig(),
    planner_id: str = "",
    discs: Sequence[Disc] = (),
) -> PlanResult:
    """One-shot planning; ``grid`` None gives NO_MAP."""
    if grid is None:
        return PlanResult(PlanError.NO_MAP, "no map received yet")
    return GridPlanner.for_map(grid, config, discs).plan(start, goal, planner_id)


def _fmt(values) -> str:
    return "(" + ", ".join(f"{v:.2f}" for v in np.asarray(values, dtype=float).ravel()) + ")"


__all__ = ["PLANNER_IDS", "SPACES", "PlannerConfig", "PlanResult", "GridPlanner", "plan_path"]
