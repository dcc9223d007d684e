"""Reproducible plans (issue 10, item 5): a path is a function of map, start, goal, planner and seed, whatever was
asked before in the process and in whichever process; the seed changes the samples; simplification still runs."""

import json
import os
import subprocess
import sys
from dataclasses import asdict, replace

import numpy as np
import pytest
from planning_maps import assert_valid_path

from urts_common.scenario import default_scenario_path, load_scenario
from urts_planning.core.occupancy import random_box_map
from urts_planning.core.planner import GridPlanner, PlannerConfig, query_seed

HERE = os.path.dirname(os.path.abspath(__file__))
# through the doorway of ``door_map``: the straight line is blocked, so OMPL searches
START, GOAL = (2.0, 2.0), (18.0, 2.0)
OTHER_QUERIES = [((1.0, 9.0), (19.0, 9.0)), ((3.0, 5.0), (17.0, 1.0)), ((18.0, 8.0), (2.0, 1.0))]
# RRTstar on its iteration budget, with a timeout that a loaded machine does not reach first
CONFIG = PlannerConfig(robot_radius=0.25, timeout=30.0, rrtstar_iterations=300)
REPRODUCIBLE = ["RRTConnect", "RRT", "RRTstar"]  # PRM is not (GridPlanner's docstring)


@pytest.mark.parametrize("space", ["R2", "SE2"])
@pytest.mark.parametrize("planner_id", REPRODUCIBLE)
def test_the_same_query_gives_the_same_path_whatever_was_asked_before(door_map, planner_id, space):
    config = replace(CONFIG, space=space)
    planner = GridPlanner.for_map(door_map, config)
    first = planner.plan(START, GOAL, planner_id)
    assert_valid_path(door_map, first, START, GOAL)
    for start, goal in OTHER_QUERIES:
        assert planner.plan(start, goal, planner_id).ok
    again = planner.plan(START, GOAL, planner_id)
    from_a_new_planner = GridPlanner.for_map(door_map, config).plan(START, GOAL, planner_id)
    assert np.array_equal(first.poses, again.poses)
    assert np.array_equal(first.poses, from_a_new_planner.poses)


# Another interpreter asks the query first (the door_map fixture's map), no OMPL random generator made before it.
CHILD = """
import json, sys
sys.path.insert(0, sys.argv[1])
from planning_maps import wall_map
from urts_planning.core.planner import GridPlanner, PlannerConfig
config = PlannerConfig(**json.loads(sys.argv[2]))
result = GridPlanner.for_map(wall_map(gap_y=(7.0, 9.0)), config).plan(tuple(json.loads(sys.argv[3])),
                                                                      tuple(json.loads(sys.argv[4])))
print(json.dumps([[float.hex(v) for v in pose] for pose in result.poses]))
"""


def test_the_same_query_in_another_process_gives_the_same_path(door_map):
    planner = GridPlanner.for_map(door_map, CONFIG)
    for start, goal in OTHER_QUERIES:  # this process has drawn from OMPL's generators before; the child has not
        planner.plan(start, goal)
    here = planner.plan(START, GOAL)
    assert here.ok and here.message == "RRTConnect"  # searched, not the straight line
    child = subprocess.run(
        [sys.executable, "-c", CHILD, HERE, json.dumps(asdict(CONFIG)), json.dumps(START), json.dumps(GOAL)],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    there = np.array([[float.fromhex(v) for v in pose] for pose in json.loads(child.stdout.strip().splitlines()[-1])])
    assert np.array_equal(here.poses, there)


def test_another_seed_gives_another_valid_path(door_map):
    paths = []
    for seed in range(8):
        result = GridPlanner.for_map(door_map, replace(CONFIG, seed=seed)).plan(START, GOAL)
        assert_valid_path(door_map, result, START, GOAL)
        paths.append(result.poses.tobytes())
    # every seed gives its own samples; after simplification some paths may coincide, not all eight
    assert len(set(paths)) > 1


def test_simplification_still_shortens_the_searched_path(door_map):
    raw = GridPlanner.for_map(door_map, replace(CONFIG, simplify_steps=0)).plan(START, GOAL)
    simplified = GridPlanner.for_map(door_map, CONFIG).plan(START, GOAL)
    assert_valid_path(door_map, raw, START, GOAL)
    assert_valid_path(door_map, simplified, START, GOAL)
    # the same seed gives the same raw path, which the simplifier shortens
    assert simplified.length < raw.length - 0.1


def test_thirty_random_queries_on_a_random_map_are_reproducible():
    rng = np.random.default_rng(2024)
    grid = random_box_map(20.0, 0.1, 0.15, rng)
    planner = GridPlanner.for_map(grid, CONFIG)
    components = planner.validity.components
    main = np.argwhere(components == np.bincount(components.ravel())[1:].argmax() + 1)
    cells = main[rng.integers(len(main), size=(30, 2))]
    pairs = [tuple(tuple((cell[::-1] + 0.5) * grid.resolution) for cell in pair) for pair in cells]
    forward = [planner.plan(start, goal) for start, goal in pairs]
    # in the other order, on another planner of the same map: each query after a different history
    other = GridPlanner.for_map(grid, CONFIG)
    backward = [other.plan(start, goal) for start, goal in reversed(pairs)][::-1]
    assert sum(r.message == "RRTConnect" for r in forward) >= 10  # most of them searched
    for (start, goal), a, b in zip(pairs, forward, backward):
        assert a.ok and b.ok, (start, goal, a.message, b.message)
        assert np.array_equal(a.poses, b.poses), (start, goal)


def test_the_query_seed_depends_on_every_input_and_suits_ompl():
    start, goal = np.array([1.0, 2.0]), np.array([3.0, 4.0])
    seeds = {
        query_seed(0, "RRTConnect", start, goal),
        query_seed(1, "RRTConnect", start, goal),
        query_seed(0, "RRT", start, goal),
        query_seed(0, "RRTConnect", goal, start),
        query_seed(0, "RRTConnect", start, goal + 1e-9),
    }
    assert len(seeds) == 5
    assert all(1 <= s < 2**31 for s in seeds)  # OMPL refuses 0
    assert query_seed(0, "RRTConnect", start, goal) == query_seed(0, "RRTConnect", (1.0, 2.0), [3.0, 4.0])


def test_a_scenario_gives_its_seed_to_the_planner():
    scenario = load_scenario(default_scenario_path())
    assert PlannerConfig().with_scenario(scenario).seed == scenario.seed != PlannerConfig().seed
