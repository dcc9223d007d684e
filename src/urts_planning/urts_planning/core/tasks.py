"""Tasks and agents as the ground station sees them (Section II.A).

Enum values equal the constants of urts_interfaces/msg/Task.msg and
AgentStatus.msg, so the node converts by value; the agent and task types and
the health are urts_common.msg_enums', shared with the behaviour planner.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from urts_common.msg_enums import AgentKind as AgentType
from urts_common.msg_enums import Health
from urts_common.msg_enums import TaskKind as TaskType


class TaskState(IntEnum):
    PENDING = 0
    ASSIGNED = 1
    ACTIVE = 2
    DONE = 3
    FAILED = 4
    CANCELLED = 5
    PREEMPTED = 6


TERMINAL_STATES = (TaskState.DONE, TaskState.FAILED, TaskState.CANCELLED)


def _points(values) -> np.ndarray:
    array = np.asarray(values, dtype=float).reshape(-1, 3) if np.size(values) else np.zeros((0, 3))
    return array


@dataclass
class Task:
    """One unit of work; ``waypoints`` (N, 3) for search routes, ``goal`` (3,) for the rest."""

    id: str
    type: TaskType
    waypoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    goal: np.ndarray = field(default_factory=lambda: np.zeros(3))
    state: TaskState = TaskState.PENDING
    agent: str = ""
    victim_id: str = ""
    priority: float = 0.0
    pinned: bool = False
    required_type: AgentType | None = None  # None: whatever the task type allows
    team: int = 0  # the team area a search route covers (0: none)
    progress: float = 0.0  # 0..1, fraction of the whole route's waypoints passed
    resume_from: float = 0.0  # progress when the current assignee was handed the task

    def __post_init__(self):
        self.type = TaskType(self.type)
        self.state = TaskState(self.state)
        self.waypoints = _points(self.waypoints)
        self.goal = np.asarray(self.goal, dtype=float).reshape(3)
        if self.required_type is not None:
            self.required_type = AgentType(self.required_type)

    @property
    def is_open(self) -> bool:
        return self.state not in TERMINAL_STATES

    @property
    def entry(self) -> np.ndarray:
        """Where the agent must go first."""
        return self.waypoints[0] if len(self.waypoints) else self.goal

    @property
    def exit(self) -> np.ndarray:
        """Where the agent is when the task is done."""
        return self.waypoints[-1] if len(self.waypoints) else self.goal

    def issued_waypoints(self) -> np.ndarray:
        """The route handed to the assignee: what was left when it got the task.

        A preempted or reassigned search resumes where it stopped; the
        assignee reports progress over this shorter route (``absorb_progress``).
        """
        if len(self.waypoints) == 0:
            return self.waypoints
        done = int(np.floor(np.clip(self.resume_from, 0.0, 1.0) * (len(self.waypoints) - 1)))
        return self.waypoints[done:]

    def absorb_progress(self, reported: float) -> None:
        """Progress over the issued route -> progress over the whole task (never backwards)."""
        reported = float(np.clip(reported, 0.0, 1.0))
        self.progress = max(self.progress, self.resume_from + (1.0 - self.resume_from) * reported)


@dataclass
class Agent:
    """An agent's state as last reported: map-frame position (3,), speed (m/s), payload (units)."""

    name: str
    type: AgentType
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    speed: float = 0.15
    health: Health = Health.OK
    payload: int = 0
    team: int = 0
    last_seen: float | None = None  # s, sim time of the last status; None: never heard from
    fallen_since: float | None = None
    dropped: bool = False  # failed for good: its tasks went elsewhere
    silent: bool = False  # not heard from for a while: its tasks went elsewhere until it reports again

    def __post_init__(self):
        self.type = AgentType(self.type)
        self.health = Health(self.health)
        self.position = np.asarray(self.position, dtype=float).reshape(3)

    @property
    def available(self) -> bool:
        return not self.dropped and not self.silent and self.health in (Health.OK, Health.DEGRADED)


def can_do(agent: Agent, task: Task) -> bool:
    """Capability constraints: who may take which task."""
    if task.required_type is not None and agent.type != task.required_type:
        return False
    if task.type == TaskType.RESCUE:
        return agent.type == AgentType.BIPED and agent.payload > 0  # bipeds carry the supplies
    if task.type == TaskType.CONFIRM:
        return agent.type == AgentType.UAV  # fly over and loiter
    if task.type == TaskType.GET_SUPPLIES:
        return agent.type == AgentType.BIPED
    return True
