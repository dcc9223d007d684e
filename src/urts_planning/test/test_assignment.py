"""Optimal assignment checked against brute force, and capability constraints."""

import itertools

import numpy as np
import pytest

from urts_planning.core.assignment import FORBIDDEN, CostModel, cost_matrix, matching_cost, solve_assignment
from urts_planning.core.tasks import Agent, AgentType, Task, TaskType


def brute_force(cost):
    """Best total over every matching (each agent: one task or idle; each task: at most one agent)."""
    n_agents, n_tasks = cost.shape
    best = 0.0
    for choice in itertools.product(range(-1, n_tasks), repeat=n_agents):
        used = [j for j in choice if j >= 0]
        if len(used) != len(set(used)) or any(not np.isfinite(cost[i, j]) for i, j in enumerate(choice) if j >= 0):
            continue
        best = min(best, sum(cost[i, j] for i, j in enumerate(choice) if j >= 0))
    return best


@pytest.mark.parametrize("seed", range(40))
def test_assignment_is_optimal_on_small_instances(seed):
    rng = np.random.default_rng(seed)
    n_agents, n_tasks = rng.integers(1, 5), rng.integers(1, 6)
    cost = rng.normal(0.0, 10.0, size=(n_agents, n_tasks))  # positive and negative: idling can be best
    cost[rng.random(cost.shape) < 0.3] = FORBIDDEN
    pairs = solve_assignment(cost)
    assert matching_cost(cost, pairs) == pytest.approx(brute_force(cost), abs=1e-9)
    assert len({i for i, _ in pairs}) == len(pairs) == len({j for _, j in pairs})
    assert all(np.isfinite(cost[i, j]) for i, j in pairs)


def test_capabilities_and_costs_from_agents_and_tasks():
    agents = [
        Agent("/team_1/uav", AgentType.UAV, (0, 0, 10), speed=5.0),
        Agent("/team_1/biped_2", AgentType.BIPED, (0, 0, 0), speed=0.2, payload=1),
        Agent("/team_1/biped_3", AgentType.BIPED, (10, 0, 0), speed=0.2, payload=0),
    ]
    tasks = [
        Task("rescue", TaskType.RESCUE, goal=(8, 0, 0), priority=10),
        Task("confirm", TaskType.CONFIRM, goal=(8, 0, 0), priority=5),
        Task("walk", TaskType.SEARCH, waypoints=[(9, 0, 0), (20, 0, 0)], required_type=AgentType.BIPED, priority=1),
    ]
    model = CostModel()
    cost = cost_matrix(agents, tasks, model)
    assert np.isinf(cost[0, 0]) and np.isinf(cost[0, 2])  # a UAV neither carries supplies nor walks
    assert np.isinf(cost[1, 1]) and np.isinf(cost[2, 0])  # bipeds do not confirm; no payload, no rescue
    assert cost[1, 0] == pytest.approx(model.biped_detour * 8.0 / 0.2 - model.task_value - 10 * model.priority_weight)
    pairs = dict(solve_assignment(cost))
    assert pairs == {0: 1, 1: 0, 2: 2}  # the payload-less biped searches even though it is nearer the victim


def test_continuation_bonus_keeps_the_current_task_against_a_slightly_better_one():
    agents = [Agent("a", AgentType.BIPED, (0, 0, 0), speed=1.0)]
    tasks = [
        Task("near", TaskType.SEARCH, waypoints=[(1, 0, 0)]),
        Task("mine", TaskType.SEARCH, waypoints=[(50, 0, 0)]),
    ]
    model = CostModel(continuation_bonus=300.0)
    assert solve_assignment(cost_matrix(agents, tasks, model)) == [(0, 0)]
    assert solve_assignment(cost_matrix(agents, tasks, model, current={"a": "mine"})) == [(0, 1)]
