"""A biped's progress through its task's targets and the path (sigma_n) it follows now (Section II.B, eq. (1)).

The path planner node feeds this its task, its odometry and its map, and publishes the path; the decision steps
k_n are taken here: why to replan (core.replanning.ReplanReason) and what the new segment is, around the agents
it yields to (core.peers) or holding short of them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .planner import GridPlanner, PlanResult
from .replanning import (
    AgentPrediction,
    FollowConfig,
    ReplanReason,
    conflict_discs,
    detour_around,
    first_conflict,
    goal_changed,
    path_blocked,
)
from .validity import GridValidity


class RouteFollower:
    """The targets of the current task, the next one to reach, and the path planned through the rest.

    Parameters
    ----------
    follow : FollowConfig
        Waypoint tolerance, prediction speed, horizon and separation.

    Attributes
    ----------
    task_id : str
        The task whose targets these are ("" for none).
    targets : numpy.ndarray
        (N, 3) points to visit in order.
    next_target : int
        Index of the first target not reached yet.
    path : numpy.ndarray
        (M, 3) x, y, yaw of the path last planned; empty for none (stop).
    holding : bool
        Whether ``path`` ends short of another agent's swept positions (no detour found).
    """

    def __init__(self, follow: FollowConfig):
        self.follow = follow
        self.task_id = ""
        self.targets = np.zeros((0, 3))
        self.next_target = 0
        self.path = np.zeros((0, 3))
        self.holding = False

    @property
    def finished(self) -> bool:
        """No target left to reach (or no task)."""
        return self.next_target >= len(self.targets)

    def set_task(self, task_id: str, targets) -> bool:
        """Take a task's ``targets`` (ignored for the empty id: no task, no path); False if nothing changed.

        The same id with targets within ``goal_changed``'s tolerance is the route already followed: the
        latched task sent again.
        """
        targets = np.asarray(targets, float).reshape(-1, 3) if task_id else np.zeros((0, 3))
        if task_id == self.task_id and not goal_changed(self.targets, targets):
            return False
        self.task_id, self.targets, self.next_target = task_id, targets, 0
        if not task_id:
            self.path = np.zeros((0, 3))
        return True

    def advance(self, position) -> None:
        """Count the targets reached, in order: each within ``waypoint_tolerance`` of the planar ``position``."""
        while (
            not self.finished
            and np.linalg.norm(self.targets[self.next_target, :2] - position) < self.follow.waypoint_tolerance
        ):
            self.next_target += 1

    def on_map(self, validity: GridValidity, position) -> ReplanReason:
        """Why a new map replans: it blocks the remaining path, or there is no path yet for a task (NONE: keep it).

        ``position`` is None before the first odometry.
        """
        if len(self.path) and position is not None and path_blocked(validity, self.path, position):
            return ReplanReason.MAP_CHANGED
        if not len(self.path) and len(self.targets):
            return ReplanReason.NO_PLAN
        return ReplanReason.NONE

    def on_check(self, position, yield_to: Sequence[AgentPrediction]) -> ReplanReason:
        """Why the periodic check replans (NONE: keep the path): no path, a hold to retry, or a loss of
        separation predicted within the horizon with an agent of ``yield_to``."""
        if self.finished:
            return ReplanReason.NONE
        if self.holding:
            return ReplanReason.AGENT_CONFLICT
        if not len(self.path):
            return ReplanReason.NO_PLAN
        f = self.follow
        if yield_to and first_conflict(self.path, position, f.speed, yield_to, f.horizon, f.min_separation):
            return ReplanReason.AGENT_CONFLICT
        return ReplanReason.NONE

    def replan(
        self, planner: GridPlanner, position, yield_to: Sequence[AgentPrediction], reason: ReplanReason
    ) -> PlanResult | None:
        """A decision step k_n: a new segment of (sigma_n) from ``position`` through the remaining targets.

        Each stretch that enters the discs swept by an agent of ``yield_to`` is replaced by a detour, or the
        path stops short of it (``holding``). On a failure the path is empty: stop rather than follow a stale
        one (``holding`` stays as it was).

        Returns
        -------
        PlanResult or None
            The route planner's answer, ``path`` updated; None when a ``REQUESTED`` step finds the hold just
            planned again: the behaviour layer asks because the hold ends short of its goal, and answering
            would start a request-and-plan loop within one sim instant (the periodic check retries).
        """
        result = planner.plan_route(position, self.targets[self.next_target :])
        if not result.ok:
            self.path = np.zeros((0, 3))
            return result
        was_holding = self.holding
        path, self.holding = result.poses, False
        if yield_to:
            f = self.follow
            discs = conflict_discs(yield_to, position, planner.config.robot_radius, f.horizon, f.min_separation)
            path, self.holding = detour_around(GridPlanner(planner.validity.with_discs(discs), planner.config), path)
        path = np.asarray(path, float).reshape(-1, 3)
        if reason == ReplanReason.REQUESTED and was_holding and self.holding and _same_path(path, self.path):
            return None
        self.path = path
        return result


def _same_path(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.allclose(a, b, atol=1e-6))
