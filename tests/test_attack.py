"""Issue 13, item 5: a sensor attack and an actuator fault during a mission (src/urts_bringup/scenarios/attack.yaml).

A false-data injection of +0.5 m on the UAV's measured x (4-14 s) and a +0.05 rad bias on biped_2's left-knee servo
target (from 3 s), with the H-infinity FTC on every agent, for 20 sim s (both victims are served by about 15 s;
the rest of the mission is the short mission's, tests/test_mission_end_to_end.py). Asserted from the run's
summary.json (built from its recording): both victims served, no fall; the UAV's estimate of the attack and
biped_2's estimate of the knee offset follow the injected truth (RMS error a fraction of the fault's RMS); the
UAV's ground-truth position stays near its reference through the attack (the baseline controller, measured in
bench/mission/attack.py, is off by twice as much during it and seven times as much as it ends; BENCHMARKS.md).

The run is also the launcher's --duration check (one mission for both, to keep the suite short): it ends at 20
sim s with exit 3 and says why, and still writes summary.json, report.json, mission.png and a recording that two
independent readers (mcap_ros2, rosbags) read back whole, every lockstep period in order.
"""

import json

import pytest
from support import SHORT_SCENARIO, check_recording, run_mission

from urts_common.scenario import load_scenario
from urts_control.core.deployment import ControllerParams

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

ATTACK_SCENARIO = SHORT_SCENARIO.parent / "attack.yaml"
#: RMS of an estimate's error over the RMS of its fault, while the fault acts (from 1 s after its onset)
ESTIMATE_ERROR_LIMIT = {"x": 0.05, "l_knee": 0.15}
#: m, RMS of the UAV's ground-truth distance to its reference from 2 to 20 s (the attack is 0.5 m for 10 s); the
#: FTC's was about 0.05 over the whole mission, the baseline's 0.10
TRUE_POSITION_RMS_LIMIT_M = 0.09
DURATION_S = 20.0
#: Estimates scored while each fault acts: at least 5 sim s of them, one every status period
MIN_SCORED = round(5.0 / ControllerParams.status_period)


def test_the_ftc_estimates_an_attack_and_a_knee_fault_while_the_victims_are_served(ros_env, tmp_path):
    out, summary = run_mission(ATTACK_SCENARIO, tmp_path, ros_env, "--duration", DURATION_S, exit_code=3)
    check_duration_stop(out, summary, tmp_path)
    estimates = {e["channel"]: e for e in summary["fault_estimation"]}
    uav = summary["tracking_error"]["/team_1/uav"]
    print(f"\nfault estimation: {summary['fault_estimation']}\nUAV tracking: {uav}")
    assert summary["victims_served"] == 2 and summary["falls"] == 0, summary
    for channel, limit in ESTIMATE_ERROR_LIMIT.items():
        entry = estimates[channel]
        assert entry["samples"] >= MIN_SCORED, entry
        assert entry["rms_error"] <= limit * entry["rms_truth"], entry
    assert uav["true_position_rms_after_2s"] <= TRUE_POSITION_RMS_LIMIT_M, uav


def check_duration_stop(out: str, summary: dict, out_dir):
    """--duration ended the unfinished mission with exit 3 and its reason, and every output file is whole."""
    agents = [agent.namespace for agent in load_scenario(ATTACK_SCENARIO).agents()]
    assert f"reached {DURATION_S:g} sim s before the mission completed" in out and "summary:" in out, out[-3000:]
    assert not summary["complete"] and summary["exit_code"] == 3 and summary["sim_time_s"] >= DURATION_S
    assert 0.0 < summary["coverage"] < 0.95  # the area seen grows from the first footprints on
    report = json.loads((out_dir / "report.json").read_text())
    assert report["exit_code"] == 3 and report["sim_time_s"] >= DURATION_S
    assert sorted(report["agents"]) == sorted(agents)
    for ns, agent in report["agents"].items():  # odometry recorded all along, a behaviour for every agent
        assert agent["final_position"] is not None and agent["behaviors"], (ns, agent)
    assert (out_dir / "mission.png").stat().st_size > 10_000
    check_recording(out_dir / "run.mcap", report["sim_time_s"], agents)
