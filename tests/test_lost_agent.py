"""Issue 13, item 3: a lost agent. The lost-agent scenario (src/urts_bringup/scenarios/lost_agent.yaml: 6 m x 6 m,
one victim, biped_2 walking to it and disabled by a scenario fault 3 s in) runs over real DDS until complete.

Asserted from the run's summary.json: biped_2 is listed as lost; every task it held (its rescue among them) went to
another agent within 2 s of sim time after the fault; the mission completes (exit 0) with the victim served by
biped_3; no lockstep miss (no period waits for the disabled agent), no traceback, no orphan process.
"""

import pytest
from support import SHORT_SCENARIO, run_mission

from urts_common.scenario import load_scenario

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

LOST_AGENT_SCENARIO = SHORT_SCENARIO.parent / "lost_agent.yaml"
#: Sim seconds from the fault to the moment each of the lost agent's tasks has another agent (issue 13, item 3)
REASSIGN_LIMIT_S = 2.0


def test_a_disabled_biped_s_tasks_go_to_the_others_within_2_s_and_the_mission_completes(ros_env, tmp_path):
    (disable,) = load_scenario(LOST_AGENT_SCENARIO).disables
    _, summary = run_mission(LOST_AGENT_SCENARIO, tmp_path, ros_env, "--no-record")
    (lost,) = summary["lost_agents"]
    delays = {t["id"]: round(t["reassigned_s"] - disable.start, 3) for t in lost["tasks"] if t["reassigned_s"]}
    print(
        f"\nlost agent: {lost['agent']} disabled at {disable.start} s, called {lost['health']} at "
        f"{lost['lost_s']} s; tasks reassigned after (sim s) {delays}; {summary['end_reason']}; "
        f"{summary['sim_time_s']} sim s in {summary['wall_time_s']} wall s (RTF {summary['real_time_factor']})"
    )
    assert lost["agent"] == disable.agent and lost["health"] in ("LOST", "FAILED")
    assert "RESCUE" in {t["type"] for t in lost["tasks"]}, lost
    for task in lost["tasks"]:
        assert task["to"] not in (None, disable.agent), task
        assert 0.0 < task["reassigned_s"] - disable.start <= REASSIGN_LIMIT_S, task
    assert summary["complete"] and summary["exit_code"] == 0
    (victim,) = summary["victims"]
    assert victim["served_by"] == "/team_1/biped_3"
    assert summary["lockstep_misses"] == 0
