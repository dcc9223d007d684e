"""Issue 13, item 4: degraded links. The degraded-links scenario (src/urts_bringup/scenarios/degraded_links.yaml:
the lost-agent mission with every agent working, 10 % of the sim's best-effort messages lost and the rest 0.2 s
late) runs over real DDS, recorded, until complete.

Asserted from the run's summary.json (built from run.mcap): the mission completes (exit 0) with the victim
served; the sim lost about its share of best-effort messages (counted and reported); no lockstep miss and no
fall; every controller's tracking error after its first 2 s stays under the bound below.
"""

import pytest
from support import SHORT_SCENARIO, run_mission

from urts_common.scenario import load_scenario

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

DEGRADED_SCENARIO = SHORT_SCENARIO.parent / "degraded_links.yaml"
#: The controllers' |e| after their first 2 s (controller_status): UAV in m (its position error as the FTC
#: estimates it), biped in rad (the joint servos' target minus measured angles, all 12 joints). Measured on this
#: scenario: lossless 0.43 m / 0.040 / 0.017 rad (UAV, biped_2, biped_3), degraded 0.31 m / 0.019 / 0.013 rad
#: (docs/BENCHMARKS.md, session 11). The bounds catch a loop that runs away, not a few cm more.
TRACKING_BOUND = {"uav": 0.8, "biped": 0.1}


def test_a_mission_on_lossy_late_best_effort_links_completes_with_tracking_bounded(ros_env, tmp_path):
    scenario = load_scenario(DEGRADED_SCENARIO)
    out, summary = run_mission(DEGRADED_SCENARIO, tmp_path, ros_env)
    links, tracking = summary["links"], summary["tracking_error"]
    print(
        f"\ndegraded links: {links['dropped']} of {links['sent']} best-effort messages lost, the rest "
        f"{links['delay_s']} s late; {summary['end_reason']}; falls {summary['falls']}, lockstep misses "
        f"{summary['lockstep_misses']}; tracking error after 2 s: "
        + ", ".join(f"{ns} {v['max_after_2s']}" for ns, v in tracking.items())
    )
    assert summary["complete"] and summary["victims_served"] == 1
    assert summary["falls"] == 0 and summary["lockstep_misses"] == 0
    assert (links["drop"], links["delay_s"]) == (scenario.links.drop, scenario.links.delay)
    assert links["sent"] > 300 and 0.05 < links["dropped"] / links["sent"] < 0.15, links
    assert "best-effort messages lost" in out
    for agent in scenario.agents():
        error = tracking[agent.namespace]["max_after_2s"]
        assert error is not None and error < TRACKING_BOUND[agent.kind], (agent.namespace, tracking)
