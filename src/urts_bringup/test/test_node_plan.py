"""The launch plan's CPU priorities: what a lockstep period waits for keeps the launcher's, the rest runs nicer."""
import os
import sys
import time

from support import DEFAULT_SCENARIO
from urts_bringup.node_plan import plan_nodes
from urts_bringup.processes import Supervisor
from urts_common.scenario import load_scenario


def test_only_the_sim_controllers_and_motion_planners_are_on_the_lockstep_path():
    nodes, _ = plan_nodes(load_scenario(DEFAULT_SCENARIO), DEFAULT_SCENARIO, "/tmp/run.mcap")
    on_path = sorted(n.label for n in nodes if n.on_lockstep_path)
    agents = ["/team_1/biped_2", "/team_1/biped_3", "/team_1/uav"]
    assert on_path == sorted(["/sim_bridge"] + [f"{a}/{n}" for a in agents for n in ("controller", "motion_planner")])
    assert {"/recorder", "/viewer", "/task_allocator", "/team_1/uav/behavior",
            "/team_1/biped_2/path_planner"} <= {n.label for n in nodes if not n.on_lockstep_path}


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
