"""The path planner node's seed: its scenario's when started with scenario_file, else the parameter's default, and
an explicit seed parameter over both (one node in this process, no other process, no discovery)."""

import pytest

rclpy = pytest.importorskip("rclpy")

from support import free_domain_id  # noqa: E402

from urts_common.scenario import default_scenario_path, load_scenario  # noqa: E402
from urts_planning.core.planner import PlannerConfig  # noqa: E402
from urts_planning.path_planner_node import PathPlannerNode  # noqa: E402


def planner_seed(*params: str) -> int:
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=free_domain_id())
    args = ["--ros-args", "-r", "__ns:=/team_1/biped_2"]
    for p in params:
        args += ["-p", p]
    node = PathPlannerNode(context=context, cli_args=args)
    try:
        assert node.get_parameter("seed").value == node.config.seed
        return node.config.seed
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_the_planner_takes_the_scenarios_seed_else_its_default_and_a_given_seed_over_both():
    scenario = default_scenario_path()
    assert load_scenario(scenario).seed != PlannerConfig().seed  # else this test could not tell them apart
    assert planner_seed() == PlannerConfig().seed
    assert planner_seed(f"scenario_file:={scenario}") == load_scenario(scenario).seed
    assert planner_seed(f"scenario_file:={scenario}", "seed:=12345") == 12345
