"""The launch plan's CPU priorities (what a lockstep period waits for keeps the launcher's, the rest runs nicer) and
its processes (--compose)."""

import os
import sys
import time
from pathlib import Path

from support import DEFAULT_SCENARIO

from urts_bringup.node_plan import (
    COMPOSE_AGENT,
    COMPOSE_ALL_BUT_SIM,
    COMPOSE_MODES,
    COMPOSE_NONE,
    group_nodes,
    plan_nodes,
)
from urts_bringup.processes import Supervisor
from urts_common.scenario import load_scenario


def test_only_the_sim_controllers_and_motion_planners_are_on_the_lockstep_path():
    nodes, _ = plan_nodes(load_scenario(DEFAULT_SCENARIO), DEFAULT_SCENARIO, "/tmp/run.mcap")
    on_path = sorted(n.label for n in nodes if n.on_lockstep_path)
    agents = ["/team_1/biped_2", "/team_1/biped_3", "/team_1/uav"]
    assert on_path == sorted(["/sim_bridge"] + [f"{a}/{n}" for a in agents for n in ("controller", "motion_planner")])
    assert {"/recorder", "/viewer", "/task_allocator", "/team_1/uav/behavior", "/team_1/biped_2/path_planner"} <= {
        n.label for n in nodes if not n.on_lockstep_path
    }


def test_a_child_started_with_a_niceness_runs_that_much_nicer():
    lines = []
    supervisor = Supervisor(dict(os.environ), lines.append)
    probe = [sys.executable, "-c", "import os; print('nice', os.nice(0))"]
    children = [supervisor.start("plain", probe), supervisor.start("nicer", probe, niceness=5)]
    for child in children:
        child.proc.wait(timeout=20)
    deadline = time.monotonic() + 5
    while len(lines) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    supervisor.stop_all()
    got = {line.split("]")[0][1:]: int(line.split()[-1]) for line in lines}
    mine = os.nice(0)
    assert got == {"plain": mine, "nicer": min(mine + 5, 19)}, lines


def test_compose_puts_an_agents_nodes_or_all_but_the_sim_and_recorder_in_one_process():
    nodes, _ = plan_nodes(load_scenario(DEFAULT_SCENARIO), DEFAULT_SCENARIO, "/tmp/run.mcap")
    alone = [(n.label, [n.label]) for n in nodes]
    processes = {
        mode: [(label, [n.label for n in members]) for label, members in group_nodes(nodes, mode)]
        for mode in COMPOSE_MODES
    }
    assert processes[COMPOSE_NONE] == alone
    agents = ["/team_1/uav", "/team_1/biped_2", "/team_1/biped_3"]
    assert processes[COMPOSE_AGENT] == alone[:4] + [(a, [n.label for n in nodes if n.namespace == a]) for a in agents]
    assert [label for label, _ in alone[:4]] == ["/recorder", "/sim_bridge", "/task_allocator", "/viewer"]
    assert processes[COMPOSE_ALL_BUT_SIM] == alone[:2] + [(COMPOSE_ALL_BUT_SIM, [label for label, _ in alone[2:]])]
    assert processes[COMPOSE_AGENT][-1][1] == [
        "/team_1/biped_3/path_planner",
        "/team_1/biped_3/behavior",
        "/team_1/biped_3/motion_planner",
        "/team_1/biped_3/controller",
    ]


def test_only_keeps_the_ground_or_a_teams_nodes_and_refuses_a_part_the_scenario_lacks():
    """--only: the ground (sim, ground station, viewer, recorder) on one host, a team's agents on another."""
    import pytest

    from urts_bringup.node_plan import GROUND, mission_parts, only_parts

    paper = str(Path(DEFAULT_SCENARIO).with_name("paper.yaml"))
    scenario = load_scenario(paper)
    nodes, _ = plan_nodes(scenario, paper, "/tmp/run.mcap")
    assert mission_parts(scenario) == [GROUND, "team_1", "team_2", "team_3"]
    ground = only_parts(nodes, scenario, [GROUND])
    assert [n.label for n in ground] == ["/recorder", "/sim_bridge", "/task_allocator", "/viewer"]
    team_2 = only_parts(nodes, scenario, ["team_2"])
    assert team_2 and all(n.namespace.startswith("/team_2/") for n in team_2)
    assert {n.label for n in only_parts(nodes, scenario, [GROUND, "team_1", "team_3"])} == {n.label for n in nodes} - {
        n.label for n in team_2
    }
    with pytest.raises(ValueError, match="no part team_4 in this scenario"):
        only_parts(nodes, scenario, ["team_4"])
