"""The launcher's crash policies (issue 13, item 2): parsing, defaults and overrides, the decision after an exit,
and the supervisor's respawn with the same arguments."""

import os
import sys
import time

import pytest
from support import DEFAULT_SCENARIO

from urts_bringup.crash_policy import (
    CONTINUE,
    DEFAULT_POLICIES,
    RESPAWN,
    SHUTDOWN,
    CrashPolicy,
    after_exit,
    parse_override,
    policies_for,
    process_policy,
)
from urts_bringup.launcher import parse_args
from urts_bringup.node_plan import plan_nodes
from urts_bringup.processes import Supervisor
from urts_common.scenario import load_scenario


def test_policies_parse_and_print_back():
    for text in ("respawn:1", "respawn:3", "shutdown", "continue"):
        assert str(CrashPolicy.parse(text)) == text
    assert CrashPolicy.parse(" respawn:5 ") == CrashPolicy(RESPAWN, 5)


@pytest.mark.parametrize(
    "parse, text, reason",
    [
        (CrashPolicy.parse, "respawn", "respawn needs a count"),
        (CrashPolicy.parse, "respawn:0", "respawn needs a count"),
        (CrashPolicy.parse, "respawn:x", "respawn needs a count"),
        (CrashPolicy.parse, "respawn:-1", "respawn needs a count"),
        (CrashPolicy.parse, "shutdown:2", "only respawn takes a count"),
        (CrashPolicy.parse, "restart", "must be respawn:N, shutdown or continue"),
        (CrashPolicy.parse, "", "must be respawn:N"),
        (parse_override, "controller", "expected NODE=POLICY"),
        (parse_override, "=shutdown", "expected NODE=POLICY"),
        (parse_override, "planner=shutdown", "no node named 'planner'"),
        (parse_override, "controller=respawn", "respawn needs a count"),
    ],
)
def test_a_bad_policy_or_override_names_the_reason(parse, text, reason):
    with pytest.raises(ValueError, match=reason):
        parse(text)


def test_a_bad_override_on_the_command_line_exits_2(capsys):
    with pytest.raises(SystemExit) as exit_info:
        parse_args(["--on-crash", "sim=respawn:2"])
    assert exit_info.value.code == 2 and "--on-crash: 'sim=respawn:2': no node named 'sim'" in capsys.readouterr().err


def test_every_planned_node_has_a_default_and_overrides_apply_by_name_then_label():
    nodes, _ = plan_nodes(load_scenario(DEFAULT_SCENARIO), DEFAULT_SCENARIO, "/tmp/run.mcap")
    pairs = [(n.name, n.label) for n in nodes]
    defaults = policies_for(pairs)
    assert defaults == {label: DEFAULT_POLICIES[name] for name, label in pairs}
    assert defaults["/sim_bridge"].action == SHUTDOWN and defaults["/recorder"].action == CONTINUE
    assert defaults["/team_1/biped_2/controller"] == CrashPolicy(RESPAWN, 3)
    overrides = [parse_override("controller=shutdown"), parse_override("/team_1/uav/controller=respawn:1")]
    policies = policies_for(pairs, overrides)
    assert policies["/team_1/biped_2/controller"].action == SHUTDOWN
    assert policies["/team_1/uav/controller"] == CrashPolicy(RESPAWN, 1)
    assert policies["/team_1/biped_2/path_planner"] == defaults["/team_1/biped_2/path_planner"]
    with pytest.raises(ValueError, match="/team_9/uav/controller=shutdown: no such node in this run"):
        policies_for(pairs, [parse_override("/team_9/uav/controller=shutdown")])


def test_respawn_up_to_the_limit_never_after_a_refused_configuration():
    policy = CrashPolicy(RESPAWN, 2)
    assert after_exit(policy, -9, 0) == (RESPAWN, "respawn 1 of 2")
    assert after_exit(policy, 1, 1) == (RESPAWN, "respawn 2 of 2")
    assert after_exit(policy, -9, 2)[0] == SHUTDOWN and "limit of respawn:2" in after_exit(policy, -9, 2)[1]
    assert after_exit(policy, 2, 0) == (SHUTDOWN, "it refused its configuration: a respawn would too")
    assert after_exit(CrashPolicy(SHUTDOWN), -9, 0) == (SHUTDOWN, "policy shutdown")
    assert after_exit(CrashPolicy(CONTINUE), 0, 0) == (CONTINUE, "policy continue")


def test_a_composed_process_takes_the_strictest_of_its_nodes_policies():
    respawn_3, respawn_1 = CrashPolicy(RESPAWN, 3), CrashPolicy(RESPAWN, 1)
    assert process_policy([respawn_3, CrashPolicy(SHUTDOWN), CrashPolicy(CONTINUE)]) == CrashPolicy(SHUTDOWN)
    assert process_policy([respawn_3, respawn_1, CrashPolicy(CONTINUE)]) == respawn_1
    assert process_policy([CrashPolicy(CONTINUE)] * 2) == CrashPolicy(CONTINUE)


def test_a_respawned_child_runs_again_with_the_same_arguments_and_niceness():
    lines = []
    supervisor = Supervisor(dict(os.environ), lines.append)
    probe = [sys.executable, "-c", "import os, sys; print('args', sys.argv[1:], 'nice', os.nice(0))", "-r", "x:=y"]
    child = supervisor.start("probe", probe, CrashPolicy(RESPAWN, 1), niceness=3)
    first = child.pid
    deadline = time.monotonic() + 20
    while not supervisor.exited() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert supervisor.exited() == [child]
    supervisor.respawn(child)
    assert child.pid != first and child.respawns == 1
    child.proc.wait(timeout=20)
    supervisor.stop_all()
    mine = os.nice(0)
    assert lines == [f"[probe] args ['-r', 'x:=y'] nice {min(mine + 3, 19)}"] * 2
