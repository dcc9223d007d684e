"""Replanning decisions: the time steps k_n that split the path (sigma_n) into segments.

Section II.B, after eq. (1): the path is made of segments (sigma_m),
m in [k_n, k_{n+1}), where k_n is a step at which a replanning decision
occurred. We decide to replan at k_n when

* the goal changes (a new task from the allocator or the commander);
* the map changes so that the remaining path leaves C_free;
* another agent's predicted position comes within the minimum separation of
  our own predicted position within a time horizon (a collision detected by
  the dynamic planner);
* someone asks (the behaviour layer's ``replan`` request), or there is no
  plan yet.

Prediction is kinematic: we move along our path at our speed, the other
agent keeps its velocity. The swept discs of the other agent then become
temporary obstacles for the new plan. To avoid both agents swerving, only
the agent of lower priority yields (the caller decides who that is).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from urts_common.parameters import parameter

from .paths import closest_index, point_at_distance, resample
from .validity import Disc, GridValidity


@dataclass(frozen=True)
class FollowConfig:
    """How a biped's path planner follows its route and keeps clear of the others; the documented fields are the
    path_planner node's parameters."""

    allow_unknown: bool = parameter(True, "Plan through unknown (-1) cells")
    min_separation: float = parameter(1.0, "Minimum centre-to-centre distance to another biped, m")
    horizon: float = parameter(8.0, "Prediction horizon for the separation check, s")
    speed: float = parameter(0.15, "Own walking speed for the prediction, m/s")
    waypoint_tolerance: float = parameter(0.3, "A waypoint counts as reached within this distance, m")
    check_period: float = parameter(0.5, "Period of the conflict check and of retries, sim s")
    stale_after: float = parameter(1.0, "Another agent's odom older than this (sim s) is predicted standing still")


class ReplanReason(IntEnum):
    NONE = 0
    NO_PLAN = 1
    GOAL_CHANGED = 2
    MAP_CHANGED = 3
    AGENT_CONFLICT = 4
    REQUESTED = 5


@dataclass(frozen=True)
class AgentPrediction:
    """Another agent seen through its odometry: map-frame position and velocity."""

    name: str
    position: tuple[float, float]
    velocity: tuple[float, float] = (0.0, 0.0)

    def at(self, times: np.ndarray) -> np.ndarray:
        """Constant-velocity prediction, (len(times), 2)."""
        return (
            np.asarray(self.position, float)[None, :]
            + np.asarray(times, float)[:, None] * np.asarray(self.velocity, float)[None, :]
        )


def goal_changed(old_goal, new_goal, tolerance: float = 0.05) -> bool:
    """A new goal (or a first one) further than ``tolerance`` from the old."""
    if old_goal is None:
        return new_goal is not None
    if new_goal is None:
        return True
    old_goal, new_goal = np.asarray(old_goal, float), np.asarray(new_goal, float)
    if old_goal.shape != new_goal.shape:
        return True
    if old_goal.size == 0:  # two empty waypoint lists: nothing changed
        return False
    return bool(np.max(np.linalg.norm(old_goal[..., :2] - new_goal[..., :2], axis=-1)) > tolerance)


def remaining_path(path, position) -> np.ndarray:
    """The part of ``path`` from the vertex nearest ``position`` on."""
    path = np.asarray(path, float)
    if len(path) == 0:
        return path
    return path[closest_index(path, position) :]


def path_blocked(validity: GridValidity, path, position) -> bool:
    """Whether the remaining path certainly leaves C_free on the (new) map: a map change that matters.

    The path is checked every half cell, whatever its pose spacing, with
    ``points_surely_blocked`` so that a path just planned is never flagged.
    """
    rest = remaining_path(path, position)
    if len(rest) == 0:
        return False
    dense = resample(rest[:, :2], 0.5 * validity.grid.resolution) if len(rest) > 1 else rest[:, :2]
    return bool(validity.points_surely_blocked(dense).any())


def predict_along_path(path, position, speed: float, times) -> np.ndarray:
    """Our own predicted positions: from the nearest vertex at ``speed`` along the path."""
    rest = remaining_path(path, position)
    if len(rest) == 0:
        return np.repeat(np.asarray(position, float)[None, :2], len(times), axis=0)
    return np.array([point_at_distance(rest, speed * t) for t in np.asarray(times, float)])


def prediction_times(horizon: float, step: float) -> np.ndarray:
    return np.arange(0.0, horizon + 1e-9, step)


def first_conflict(
    path,
    position,
    speed: float,
    others: Sequence[AgentPrediction],
    horizon: float,
    min_separation: float,
    step: float = 0.25,
) -> tuple[str, float] | None:
    """(agent name, time) of the earliest predicted loss of separation within the horizon, or None."""
    times = prediction_times(horizon, step)
    own = predict_along_path(path, position, speed, times)
    best = None
    for other in others:
        gap = np.linalg.norm(own - other.at(times), axis=1)
        hits = np.flatnonzero(gap < min_separation)
        if len(hits) and (best is None or times[hits[0]] < best[1]):
            best = (other.name, float(times[hits[0]]))
    return best


def conflict_discs(
    others: Sequence[AgentPrediction],
    position,
    robot_radius: float,
    horizon: float,
    min_separation: float,
    step: float = 0.25,
) -> list[Disc]:
    """Discs that keep our centre ``min_separation`` from each other agent's predicted centres.

    A disc that already contains our position is shrunk to just exclude it,
    so the plan may move away from a too-close agent but never towards it.
    """
    times = prediction_times(horizon, step)
    here = np.asarray(position, float)[:2]
    discs: list[Disc] = []
    for other in others:
        for centre in other.at(times):
            radius = max(min_separation - robot_radius, 0.0)
            inside = float(np.linalg.norm(here - centre)) - robot_radius
            radius = min(radius, max(inside - 1e-3, 0.0))
            discs.append((float(centre[0]), float(centre[1]), radius))
    return discs


def hold_short(path, validity: GridValidity) -> np.ndarray:
    """The longest prefix of ``path`` that is valid under ``validity`` (its discs included).

    When no detour exists, the yielding agent stops short of the other
    agent's swept positions and waits for the next decision step.
    """
    path = np.asarray(path, float)
    if len(path) == 0:
        return path
    ok = validity.points_valid(path[:, :2])
    bad = np.flatnonzero(~ok)
    return path[: bad[0]] if len(bad) else path


def without_repeats(path, tolerance: float = 1e-6) -> np.ndarray:
    """``path`` without consecutive poses closer than ``tolerance`` (a follower reads a zero-length
    step as "go back to that vertex": spliced stretches repeat their joint vertex)."""
    path = np.asarray(path, float)
    if len(path) < 2:
        return path
    keep = np.concatenate([[True], np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1) > tolerance])
    return path[keep]


def detour_around(planner, route) -> tuple[np.ndarray, bool]:
    """(path, holding): ``route`` with each stretch that enters the planner's discs replaced by a detour.

    ``planner`` is a GridPlanner whose validity holds the other agents'
    discs. A stretch with no detour ends the path just before it and
    ``holding`` is True: the agent waits there for the next decision step.
    """
    path, holding = _detour_around(planner, np.asarray(route, float))
    return without_repeats(path), holding


def _detour_around(planner, route) -> tuple[np.ndarray, bool]:
    validity = planner.validity
    path = route[:1]
    rest = route
    while len(rest):
        ok = validity.points_valid(rest[:, :2])
        bad = np.flatnonzero(~ok)
        if len(bad) == 0:
            return np.vstack([path, rest[1:]]) if len(path) else rest, False
        clear_after = np.flatnonzero(ok[bad[0] :])
        if bad[0] == 0 or len(clear_after) == 0:
            return np.vstack([path, rest[1 : bad[0]]]) if bad[0] > 1 else path, True
        rejoin = bad[0] + clear_after[0]
        detour = planner.plan(rest[bad[0] - 1], rest[rejoin])
        if not detour.ok:
            return np.vstack([path, rest[1 : bad[0]]]), True
        path = np.vstack([path, rest[1 : bad[0] - 1], detour.poses])
        rest = rest[rejoin:]
    return path, False


@dataclass
class ReplanLog:
    """The decision steps k_n and their reasons, for diagnostics and tests."""

    decisions: list[tuple[float, ReplanReason]] = field(default_factory=list)

    def record(self, stamp: float, reason: ReplanReason) -> None:
        if reason != ReplanReason.NONE:
            self.decisions.append((stamp, reason))

    def segments(self, end: float) -> list[tuple[float, float, ReplanReason]]:
        """[k_n, k_{n+1}) intervals with the reason that opened each."""
        stamps = [s for s, _ in self.decisions] + [end]
        return [(stamps[i], stamps[i + 1], r) for i, (_, r) in enumerate(self.decisions)]


__all__ = [
    "FollowConfig",
    "ReplanReason",
    "AgentPrediction",
    "goal_changed",
    "remaining_path",
    "path_blocked",
    "predict_along_path",
    "prediction_times",
    "first_conflict",
    "conflict_discs",
    "hold_short",
    "detour_around",
    "ReplanLog",
]
