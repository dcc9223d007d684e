"""Optimal one-task-per-agent assignment (Section II.A, the MRTA problem).

For agents i and open tasks j the cost of the pair is

    c_ij = d_ij / v_i - (V + w p_j) - B [j is i's current task],

with d_ij the path-length estimate from agent i to the task's entry point
(Euclidean times a detour factor; UAVs fly straight, Assumption 2.4), v_i
the agent's speed, p_j the task's priority, V a value of serving any task
(larger than any travel time, so no agent idles while it could work), w the
seconds one priority unit is worth and B a bonus for continuing the current
task (hysteresis: switching must gain more than B). Pairs that break a
capability constraint (``can_do``) are forbidden.

We minimise the sum of c_ij over matchings, each agent with at most one task
and each task with at most one agent. Appending one zero-cost "idle" column
per agent turns this into a rectangular linear assignment problem, solved
exactly by scipy's ``linear_sum_assignment`` (a Jonker-Volgenant variant).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from .tasks import Agent, AgentType, Task, can_do

FORBIDDEN = np.inf


@dataclass(frozen=True)
class CostModel:
    task_value: float = 1.0e5  # s: serving a task beats idling whatever the travel
    priority_weight: float = 100.0  # s per priority unit
    continuation_bonus: float = 300.0  # s: keep the current task unless this much is gained
    biped_detour: float = 1.3  # path length / straight distance, on the ground
    uav_detour: float = 1.0  # Assumption 2.4: UAVs fly straight


def travel_time(agent: Agent, target, model: CostModel) -> float:
    """Path-length estimate over speed (s)."""
    detour = model.uav_detour if agent.type == AgentType.UAV else model.biped_detour
    distance = float(np.linalg.norm(np.asarray(target, float)[:2] - agent.position[:2]))
    return detour * distance / max(agent.speed, 1e-6)


def cost_matrix(
    agents: Sequence[Agent],
    tasks: Sequence[Task],
    model: CostModel = CostModel(),
    positions: np.ndarray | None = None,
    current: dict[str, str] | None = None,
) -> np.ndarray:
    """c_ij as above; ``positions`` overrides where each agent starts (for later queue rounds)."""
    current = current or {}
    cost = np.full((len(agents), len(tasks)), FORBIDDEN)
    for i, agent in enumerate(agents):
        start = agent if positions is None else _moved(agent, positions[i])
        for j, task in enumerate(tasks):
            if not can_do(agent, task):
                continue
            c = travel_time(start, task.entry, model) - model.task_value - model.priority_weight * task.priority
            if current.get(agent.name) == task.id:
                c -= model.continuation_bonus
            cost[i, j] = c
    return cost


def solve_assignment(cost: np.ndarray) -> list[tuple[int, int]]:
    """Minimum-cost matching as (agent index, task index) pairs; forbidden pairs never appear."""
    cost = np.asarray(cost, dtype=float)
    n_agents, n_tasks = cost.shape
    if n_agents == 0 or n_tasks == 0:
        return []
    finite = np.isfinite(cost)
    # Forbidden pairs get a cost no optimum would pay: worse than idling everyone else.
    big = (np.abs(cost[finite]).sum() + 1.0) * 2.0 if finite.any() else 1.0
    idle = np.full((n_agents, n_agents), big)
    np.fill_diagonal(idle, 0.0)
    padded = np.hstack([np.where(finite, cost, big), idle])
    rows, cols = linear_sum_assignment(padded)
    return [(int(i), int(j)) for i, j in zip(rows, cols) if j < n_tasks and finite[i, j]]


def matching_cost(cost: np.ndarray, pairs: Sequence[tuple[int, int]]) -> float:
    return float(sum(cost[i, j] for i, j in pairs))


def _moved(agent: Agent, position) -> Agent:
    return Agent(
        agent.name, agent.type, np.asarray(position, float), agent.speed, agent.health, agent.payload, agent.team
    )
