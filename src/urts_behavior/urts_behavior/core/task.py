"""The task as the behaviour layer sees it (paper Section II.A hands it down)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from urts_behavior.core.behaviors import Behavior
from urts_common.msg_enums import AgentKind, TaskKind


@dataclass(frozen=True)
class TaskSpec:
    """One assignment: ``waypoints`` (K, 3) and ``goal`` (3,) in the map frame, m."""

    id: str
    kind: TaskKind
    waypoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    goal: np.ndarray | None = None
    priority: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "waypoints", np.asarray(self.waypoints, dtype=float).reshape(-1, 3))
        if self.goal is not None:
            object.__setattr__(self, "goal", np.asarray(self.goal, dtype=float).reshape(3))

    @property
    def destination(self) -> np.ndarray | None:
        """Where the task ends: the goal, or for a search the last waypoint."""
        if self.kind == TaskKind.SEARCH and len(self.waypoints):
            return self.waypoints[-1]
        if self.goal is not None:
            return self.goal
        return self.waypoints[-1] if len(self.waypoints) else None

    def route(self) -> np.ndarray:
        """Waypoints then the goal when it is not already the last one (Assumption 2.4 for UAVs)."""
        points = list(self.waypoints)
        end = self.destination
        if end is not None and (not points or np.linalg.norm(points[-1] - end) > 1e-9):
            points.append(end)
        return np.array(points).reshape(-1, 3)

    def same_as(self, other: TaskSpec) -> bool:
        """Same assignment (a re-publication with a new state is not a new task)."""
        a, b = self.destination, other.destination
        same_end = (a is None and b is None) or (a is not None and b is not None and np.allclose(a, b))
        return (
            self.id == other.id
            and self.kind == other.kind
            and same_end
            and self.waypoints.shape == other.waypoints.shape
            and np.allclose(self.waypoints, other.waypoints)
        )


def final_action(kind: AgentKind, task: TaskKind) -> Behavior | None:
    """The action that completes a task at its destination; None when arriving completes it."""
    if kind == AgentKind.UAV:
        return Behavior.UAV_LOOK_AROUND if task == TaskKind.CONFIRM else None
    return {TaskKind.RESCUE: Behavior.PUT_SUPPLIES, TaskKind.GET_SUPPLIES: Behavior.GET_SUPPLIES}.get(task)
