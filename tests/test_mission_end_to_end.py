"""The whole mission over real DDS, end to end (issue 11, "Must show"): the short scenario (8 m x 8 m, two
victims, one UAV and two bipeds) runs until the ground station reports it complete, and the launcher exits 0.

Asserted from the run's summary.json: complete, the area seen >= 95 % of the free area, every victim found
and served, no fall, no lockstep miss, and the end well before the scenario's duration. The recording is
checked on the attack mission (tests/test_attack.py, support.check_recording).
"""

import pytest
from support import SHORT_SCENARIO, run_mission

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)


def test_the_short_mission_completes_with_every_victim_served_and_no_fall(ros_env, tmp_path):
    _, summary = run_mission(SHORT_SCENARIO, tmp_path, ros_env, "--no-record")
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
