"""The whole mission over real DDS, end to end (issue 11, "Must show"): the short scenario (8 m x 8 m, two
victims, one UAV and two bipeds) runs until the ground station reports it complete, and the launcher exits 0.

Asserted from the run's summary.json: complete, the area seen >= 95 % of the free area, every victim found
and served, no fall, no lockstep miss, and the end well before the scenario's duration. The recording is
checked by the launcher's duration test (test_launcher_run.check_recording).
"""

import json
import subprocess

from support import SHORT_SCENARIO, child_pids, launcher_cmd, pid_alive


def test_the_short_mission_completes_with_every_victim_served_and_no_fall(ros_env, tmp_path):
    result = subprocess.run(
        launcher_cmd(SHORT_SCENARIO, "--out", str(tmp_path), "--no-record"),
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    out = result.stdout + result.stderr
    assert result.returncode == 0, out[-6000:]
    assert not [p for p in child_pids(out) if pid_alive(p)], "orphan child processes"
    summary = json.loads((tmp_path / "summary.json").read_text())
    print(
        f"\nshort mission: {summary['end_reason']}; {summary['sim_time_s']} sim s in {summary['wall_time_s']} wall s "
        f"(RTF {summary['real_time_factor']}); area seen {100 * summary['coverage']:.1f} %; "
        + ", ".join(
            f"{v['id']} found {v['found_s']} s, served {v['served_s']} s by {v['served_by']}"
            for v in summary["victims"]
        )
    )
    assert summary["complete"] and summary["exit_code"] == 0
    assert summary["coverage"] >= 0.95
    assert summary["victims_found"] == summary["victims_served"] == summary["victims_total"] == 2
    assert all(v["served_s"] is not None and v["served_s"] >= v["found_s"] for v in summary["victims"])
    assert summary["falls"] == 0 and summary["lockstep_misses"] == 0
    assert summary["sim_time_s"] < 90.0
