"""The ground station's dynamic task allocation (Section II.A, Remark 1).

State: the agents, every task ever created, and one queue per agent. Each
event (a detection, a status, a commander's order) changes the state and
the queues are rebuilt:

1. pinned tasks go first in their agent's queue (the commander's word,
   Remark 1, overrides the optimiser);
2. round r = 0, 1, ...: one optimal assignment (``solve_assignment``) of
   the still unqueued open tasks to the agents, each agent starting where
   its queue so far ends; the winners are appended to the queues. Round 0
   favours each agent's current task (hysteresis), so only a clearly better
   task, e.g. a rescue, preempts it.

A task is never dropped: a preempted task goes back into the pool with the
route still to cover, and the tasks of an agent that cannot work are
unassigned and queued to the others: at once for one that reports itself
lost or failed (dropped for good), fallen (until it is up again), or that has
not been heard from for ``silent_after`` (until it reports again; lost for
good after ``status_timeout``). Every round is optimal for its single-task problem;
the queue as a whole is the usual sequential-assignment heuristic of MRTA.

Supplies (the paper's "get supplies", Section III): while more victims wait
than the loaded bipeds carry, an empty biped gets a GET_SUPPLIES task to its
team's depot, pinned to it, so it goes first. The mission is complete (``summary``) when
the area seen (``coverage``, from the sim's /coverage) reaches
``complete_coverage`` and every victim found so far is served.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from urts_common.parameters import parameter

from .assignment import CostModel, cost_matrix, solve_assignment
from .tasks import Agent, AgentType, Health, Task, TaskState, TaskType, can_do


@dataclass(frozen=True)
class AllocatorConfig:
    costs: CostModel = CostModel()
    search_priority: float = 1.0
    rescue_priority: float = 10.0
    confirm_priority: float = 5.0
    confirm_with_uav: bool = True  # a UAV flies over each new victim and loiters
    victim_merge_radius: float = 2.0  # m: detections closer than this are one victim
    # 3 statuses (0.5 s apart) missed; the largest gap measured between two statuses of a mission is 0.52 s
    # (docs/planning.md)
    silent_after: float = parameter(
        1.5, "Sim seconds without a status before an agent's tasks go to others (until it reports)"
    )
    status_timeout: float = parameter(3.0, "Sim seconds without a status before an agent is lost")
    fallen_timeout: float = parameter(5.0, "Sim seconds fallen before an agent counts as failed")
    done_progress: float = 0.999  # reported progress that completes a task
    complete_coverage: float = 0.95  # seen fraction of the free area that, with every found victim served, ends it


@dataclass
class Victim:
    id: str
    position: np.ndarray
    rescued: bool = False


@dataclass
class TaskAllocator:
    """Pure-Python allocator state; the node feeds it messages and publishes ``tasks`` and ``queues``."""

    config: AllocatorConfig = AllocatorConfig()
    agents: dict[str, Agent] = field(default_factory=dict)
    tasks: dict[str, Task] = field(default_factory=dict)
    queues: dict[str, list[str]] = field(default_factory=dict)
    victims: dict[str, Victim] = field(default_factory=dict)
    _ids: Iterable[int] = field(default_factory=lambda: itertools.count(1))
    _working_on: dict[str, str] = field(default_factory=dict)  # agent -> task it reports as its own
    depots: dict[int, np.ndarray] = field(default_factory=dict)  # team -> where its bipeds get supplies
    coverage: float = 0.0  # seen fraction of the free area, as last reported

    # ------------------------------------------------------------- agents
    def add_agent(self, agent: Agent) -> None:
        self.agents[agent.name] = agent
        self.queues.setdefault(agent.name, [])

    def update_agent(
        self,
        name: str,
        now: float,
        position=None,
        health: Health | None = None,
        payload: int | None = None,
        task_id: str = "",
        progress: float = 0.0,
    ) -> bool:
        """Apply one status report; True if the queues need rebuilding."""
        agent = self.agents.get(name)
        if agent is None or agent.dropped:
            return False
        agent.last_seen = now
        dirty = agent.silent  # heard again: it may work again
        agent.silent = False
        if position is not None:
            agent.position = np.asarray(position, float).reshape(3)
        if payload is not None:
            agent.payload = int(payload)
        if health is not None and Health(health) != agent.health:
            agent.health = Health(health)
            agent.fallen_since = now if agent.health == Health.FALLEN else None
            dirty = True
        if agent.health in (Health.LOST, Health.FAILED):
            return self.drop_agent(name) or dirty
        task = self.tasks.get(task_id)
        if task is not None and task.agent == name and task.is_open:
            task.absorb_progress(progress)
            head = self.current_task(name)
            if head is not None and head.id == task_id:  # a stale report of a preempted task is not work
                self._working_on[name] = task_id
                task.state = TaskState.ACTIVE
            if task.progress >= self.config.done_progress:
                self._finish(task, TaskState.DONE)
                dirty = True
        return dirty

    def check_timeouts(self, now: float) -> list[str]:
        """Agents that can no longer work, each named once: silent for ``silent_after`` (until they report
        again), and dropped: silent for ``status_timeout`` or fallen for ``fallen_timeout``."""
        changed = []
        for agent in self.agents.values():
            if agent.dropped or agent.last_seen is None:  # silence counts only after a first report
                continue
            quiet = now - agent.last_seen
            fallen = agent.fallen_since is not None and now - agent.fallen_since > self.config.fallen_timeout
            if quiet > self.config.status_timeout or fallen:
                agent.health = Health.LOST if quiet > self.config.status_timeout else Health.FAILED
                self.drop_agent(agent.name)
                changed.append(agent.name)
            elif quiet > self.config.silent_after and not agent.silent:
                agent.silent = True
                changed.append(agent.name)
        return changed

    def drop_agent(self, name: str) -> bool:
        """A failed agent: every task it held goes back to the pool (pins released)."""
        agent = self.agents[name]
        if agent.dropped:
            return False
        agent.dropped = True
        for task_id in self.queues.get(name, []):
            task = self.tasks[task_id]
            task.pinned = False
            task.agent = ""
            task.state = TaskState.PENDING
        self.queues[name] = []
        self._working_on.pop(name, None)
        return True

    # -------------------------------------------------------------- tasks
    def new_id(self, prefix: str) -> str:
        while True:
            candidate = f"{prefix}_{next(self._ids)}"
            if candidate not in self.tasks:
                return candidate

    def add_task(self, task: Task) -> str:
        """Add a task (an id is made if it has none); returns its id."""
        if not task.id:
            task.id = self.new_id(task.type.name.lower())
        if task.id in self.tasks and self.tasks[task.id].is_open:
            raise ValueError(f"task {task.id!r} already exists")
        task.state, task.agent = TaskState.PENDING, task.agent if task.pinned else ""
        self.tasks[task.id] = task
        return task.id

    def cancel(self, task_id: str) -> tuple[bool, str]:
        task = self.tasks.get(task_id)
        if task is None:
            return False, f"no task {task_id!r}"
        if not task.is_open:
            return False, f"task {task_id!r} is already {task.state.name}"
        self._finish(task, TaskState.CANCELLED)
        return True, f"task {task_id!r} cancelled"

    def pin(self, task_id: str, agent_name: str) -> tuple[bool, str]:
        """Commander's override: this agent does this task next, whatever the optimiser thinks."""
        task = self.tasks.get(task_id)
        agent = self.agents.get(agent_name)
        if agent is None:
            return False, f"no agent {agent_name!r} in this mission"
        if task is None or not task.is_open:
            return False, f"no open task {task_id!r}"
        if not agent.available:
            return False, f"agent {agent_name!r} is unavailable"
        if not can_do(agent, task):
            return False, f"agent {agent_name!r} cannot do a {task.type.name} task"
        task.pinned, task.agent = True, agent_name
        return True, f"task {task_id!r} pinned to {agent_name}"

    def on_detection(self, victim_id: str, position, detected_by: str = "") -> list[str]:
        """A victim seen: new rescue (and confirm) tasks unless it is already known; their ids."""
        position = np.asarray(position, float).reshape(3)
        for victim in self.victims.values():
            same_id = victim_id and victim.id == victim_id
            if same_id or np.linalg.norm(victim.position[:2] - position[:2]) < self.config.victim_merge_radius:
                return []
        victim_id = victim_id or f"victim_{len(self.victims) + 1}"
        self.victims[victim_id] = Victim(victim_id, position)
        ground = np.array([position[0], position[1], 0.0])
        created = [
            self.add_task(
                Task("", TaskType.RESCUE, goal=ground, victim_id=victim_id, priority=self.config.rescue_priority)
            )
        ]
        if self.config.confirm_with_uav:
            created.append(
                self.add_task(
                    Task("", TaskType.CONFIRM, goal=ground, victim_id=victim_id, priority=self.config.confirm_priority)
                )
            )
        return created

    def _finish(self, task: Task, state: TaskState) -> None:
        task.state = state
        if task.agent in self.queues and task.id in self.queues[task.agent]:
            self.queues[task.agent].remove(task.id)
        if self._working_on.get(task.agent) == task.id:
            del self._working_on[task.agent]
        if state == TaskState.DONE and task.type == TaskType.RESCUE and task.victim_id in self.victims:
            self.victims[task.victim_id].rescued = True
        if state == TaskState.DONE and task.type == TaskType.GET_SUPPLIES and task.agent in self.agents:
            agent = self.agents[task.agent]  # loaded: its next status says how much; until then, not empty
            agent.payload = max(agent.payload, 1)
        if state == TaskState.DONE:
            task.progress = 1.0

    # ------------------------------------------------------------ solving
    def _resupply(self) -> None:
        """GET_SUPPLIES tasks, pinned, for as many empty bipeds (those nearest their depot first) as rescues
        wait beyond what the loaded bipeds and the errands already under way can carry: sending every
        empty biped sent two to one depot, where one then yielded to the other."""
        bipeds = [a for a in self.agents.values() if a.type == AgentType.BIPED and a.available]
        fetching = {t.agent for t in self.tasks.values() if t.type == TaskType.GET_SUPPLIES and t.is_open}
        waiting = sum(t.type == TaskType.RESCUE and t.is_open for t in self.tasks.values())
        need = waiting - sum(a.payload for a in bipeds) - len(fetching)
        empty = [a for a in bipeds if a.payload == 0 and a.name not in fetching and a.team in self.depots]
        empty.sort(key=lambda a: float(np.linalg.norm(a.position[:2] - self.depots[a.team][:2])))
        for agent in empty[: max(need, 0)]:
            task = Task(
                self.new_id("get_supplies"),
                TaskType.GET_SUPPLIES,
                goal=self.depots[agent.team],
                team=agent.team,
                priority=self.config.rescue_priority,
            )
            self.add_task(task)
            task.pinned, task.agent = True, agent.name

    def reassign(self) -> None:
        """Rebuild every queue (see the module docstring)."""
        self._resupply()
        agents = [a for a in self.agents.values() if a.available]
        queues: dict[str, list[str]] = {a.name: [] for a in agents}
        open_tasks = [t for t in self.tasks.values() if t.is_open]
        for task in open_tasks:
            if task.pinned and task.agent in queues:
                queues[task.agent].append(task.id)
            elif task.pinned:  # pinned to someone gone: back to the optimiser
                task.pinned = False
        positions = {a.name: (self.tasks[queues[a.name][-1]].exit if queues[a.name] else a.position) for a in agents}
        pool = [t for t in open_tasks if not t.pinned]
        first_round = True
        while pool and agents:
            current = self._working_on if first_round else {}
            cost = cost_matrix(
                agents,
                pool,
                self.config.costs,
                positions=np.array([positions[a.name] for a in agents]),
                current=current,
            )
            pairs = solve_assignment(cost)
            if not pairs:
                break
            for i, j in pairs:
                queues[agents[i].name].append(pool[j].id)
                positions[agents[i].name] = pool[j].exit
            taken = {j for _, j in pairs}
            pool = [t for j, t in enumerate(pool) if j not in taken]
            first_round = False
        for task in pool:
            task.agent = ""
            task.state = (
                TaskState.PREEMPTED if task.state in (TaskState.ACTIVE, TaskState.PREEMPTED) else TaskState.PENDING
            )
        for name, queue in queues.items():
            for position, task_id in enumerate(queue):
                self._place(self.tasks[task_id], name, head=position == 0)
        self.queues = {name: queues.get(name, []) for name in self.queues}
        self._working_on = {
            name: task_id
            for name, task_id in self._working_on.items()
            if self.queues.get(name) and self.queues[name][0] == task_id
        }

    @staticmethod
    def _place(task: Task, agent: str, head: bool) -> None:
        """Task state from its place in a queue: a task bumped while being worked on is PREEMPTED."""
        moved = task.agent != agent
        task.agent = agent
        if head:
            if task.state != TaskState.ACTIVE or moved:
                task.state = TaskState.ASSIGNED
                task.resume_from = task.progress
        elif task.state == TaskState.ACTIVE:
            task.state = TaskState.PREEMPTED
        elif task.state == TaskState.PENDING:
            task.state = TaskState.ASSIGNED

    # ------------------------------------------------------------- output
    def current_task(self, agent_name: str) -> Task | None:
        queue = self.queues.get(agent_name) or []
        return self.tasks[queue[0]] if queue else None

    def open_tasks(self) -> list[Task]:
        return [t for t in self.tasks.values() if t.is_open]

    def summary(self) -> dict[str, float]:
        """Counts for /mission; coverage is the area seen (``coverage``)."""
        states = [t.state for t in self.tasks.values()]
        served = all(v.rescued for v in self.victims.values())
        return {
            "victims_total": len(self.victims),
            "victims_found": len(self.victims),
            "victims_rescued": sum(v.rescued for v in self.victims.values()),
            "tasks_pending": sum(1 for t in self.tasks.values() if t.is_open and not t.agent),
            "tasks_active": sum(s == TaskState.ACTIVE for s in states),
            "tasks_done": sum(s == TaskState.DONE for s in states),
            "coverage": self.coverage,
            "complete": self.coverage >= self.config.complete_coverage and served,
        }


__all__ = ["AllocatorConfig", "Victim", "TaskAllocator"]
