"""urts_planning benchmark: planning time on a 100 m x 100 m map, allocation time for 10 agents x 30 tasks.

    .venv/bin/python bench/planning/bench_planning.py [--queries 50] [--seed 0]

Map: 0.1 m cells (1000 x 1000), random axis-aligned boxes of 1-4 m side
until 10 % of the cells are occupied, robot radius 0.25 m. Each query joins
two random valid points at least 50 m apart (same connected component).
Times are wall-clock per ``GridPlanner.plan`` call, which includes the
endpoint checks, the OMPL solve, simplification and resampling, but not the
once-per-map distance transform (reported separately).
Allocation: ``TaskAllocator.reassign`` (every queue rebuilt, all rounds) for
10 agents (3 UAVs, 7 bipeds with payload) and 30 open tasks (search,
rescue and confirm mixed), positions uniform on the same square.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from urts_planning.core.allocator import TaskAllocator
from urts_planning.core.assignment import cost_matrix, solve_assignment
from urts_planning.core.occupancy import random_box_map
from urts_planning.core.planner import GridPlanner, PlannerConfig
from urts_planning.core.tasks import Agent, AgentType, Task, TaskType


def planning(queries: int, seed: int, planners) -> dict:
    rng = np.random.default_rng(seed)
    grid = random_box_map(100.0, 0.1, 0.10, rng)
    t0 = time.perf_counter()
    base = GridPlanner.for_map(grid, PlannerConfig(robot_radius=0.25, timeout=2.0))
    _ = base.validity.components
    prep = time.perf_counter() - t0
    valid = np.argwhere(base.validity.components == np.bincount(base.validity.components.ravel())[1:].argmax() + 1)
    pairs = []
    while len(pairs) < queries:
        a, b = valid[rng.integers(len(valid), size=2)]
        pa, pb = (a[::-1] + 0.5) * grid.resolution, (b[::-1] + 0.5) * grid.resolution
        if np.linalg.norm(pa - pb) >= 50.0:
            pairs.append((pa, pb))
    out = {
        "map": "100 m x 100 m, 0.1 m, 10 % boxes 1-4 m",
        "occupied": float(grid.obstacle_mask.mean()),
        "prep_s": prep,
        "queries": queries,
    }
    for planner_id in planners:
        planner = GridPlanner(
            base.validity, PlannerConfig(robot_radius=0.25, timeout=2.0 if planner_id != "RRTstar" else 0.2)
        )
        times, fails = [], 0
        for start, goal in pairs:
            result = planner.plan(start, goal, planner_id)
            times.append(result.planning_time)
            fails += not result.ok
        times = np.array(times) * 1e3
        out[planner_id] = {
            "median_ms": float(np.median(times)),
            "p95_ms": float(np.percentile(times, 95)),
            "max_ms": float(times.max()),
            "failures": fails,
        }
    return out


def allocation(repeats: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    times, round0 = [], []
    for _ in range(repeats):
        allocator = TaskAllocator()
        for k in range(10):
            kind = AgentType.UAV if k < 3 else AgentType.BIPED
            position = np.append(rng.uniform(0, 100, 2), 10.0 if kind == AgentType.UAV else 0.0)
            allocator.add_agent(
                Agent(
                    f"/team_{k % 3 + 1}/agent_{k}",
                    kind,
                    position,
                    speed=4.0 if kind == AgentType.UAV else 0.2,
                    payload=1,
                )
            )
        for j in range(30):
            kind = (TaskType.SEARCH, TaskType.SEARCH, TaskType.RESCUE, TaskType.CONFIRM)[j % 4]
            where = np.append(rng.uniform(0, 100, 2), 0.0)
            if kind == TaskType.SEARCH:
                required = AgentType.UAV if j % 8 == 0 else AgentType.BIPED
                route = where + np.outer(np.arange(10), [1.0, 0.0, 0.0])
                allocator.add_task(Task("", kind, waypoints=route, required_type=required, priority=1.0))
            else:
                allocator.add_task(Task("", kind, goal=where, priority=10.0 if kind == TaskType.RESCUE else 5.0))
        agents, tasks = list(allocator.agents.values()), allocator.open_tasks()
        t0 = time.perf_counter()
        solve_assignment(cost_matrix(agents, tasks))
        round0.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        allocator.reassign()
        times.append(time.perf_counter() - t0)
        assert sum(len(q) for q in allocator.queues.values()) == 30  # every task queued
    times, round0 = np.array(times) * 1e3, np.array(round0) * 1e3
    return {
        "agents": 10,
        "tasks": 30,
        "repeats": repeats,
        "one_assignment_median_ms": float(np.median(round0)),
        "one_assignment_p95_ms": float(np.percentile(round0, 95)),
        "reassign_median_ms": float(np.median(times)),
        "reassign_p95_ms": float(np.percentile(times, 95)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--planners", default="RRTConnect,RRT,PRM,RRTstar")
    args = parser.parse_args()
    report = {
        "machine": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "planning": planning(args.queries, args.seed, args.planners.split(",")),
        "allocation": allocation(args.repeats, args.seed),
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
