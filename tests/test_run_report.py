"""The run report without DDS: what the monitor records becomes report.json and mission.png."""

import json

import pytest
from support import DEFAULT_SCENARIO

from urts_bringup.run_report import TRACK_PERIOD, Recording, RunOutcome, write_report
from urts_common.scenario import load_scenario


def test_recording_subsamples_tracks_and_keeps_changes_only():
    rec = Recording()
    for k in range(101):  # 1 s of odometry at 100 Hz along x
        rec.add_odom("/team_1/biped_2", 0.01 * k, (0.01 * k, 0.0, 0.3))
    assert len(rec.tracks["/team_1/biped_2"]) == pytest.approx(1.0 / TRACK_PERIOD + 1, abs=1)
    for t, name in [(0.0, "STANDING"), (0.5, "STANDING"), (1.0, "WALKING"), (2.0, "STANDING")]:
        rec.add_behavior("/team_1/biped_2", t, name)
    assert [n for _, n in rec.behaviors["/team_1/biped_2"]] == ["STANDING", "WALKING", "STANDING"]
    rec.add_detection(3.0, "v1", "/team_1/uav", (5.0, 5.0, 0.0))
    rec.add_detection(4.0, "v1", "/team_1/biped_2", (5.0, 5.0, 0.0))  # reported again by another agent
    assert [d["agent"] for d in rec.detections] == ["/team_1/uav"]


def test_report_json_and_plot(tmp_path):
    scenario = load_scenario(DEFAULT_SCENARIO)
    rec = Recording()
    for k in range(50):
        rec.add_odom("/team_1/biped_2", 0.1 * k, (1.0 + 0.02 * k, 2.0, 0.3))
    rec.add_behavior("/team_1/biped_2", 0.0, "WALKING")
    rec.add_detection(2.0, scenario.victims[0].id, "/team_1/uav", (*scenario.victims[0].position, 0.0))
    written = write_report(tmp_path / "run", RunOutcome(scenario, rec, sim_time=5.0, wall=10.0, exit_code=0))
    report = json.loads(written[1].read_text())
    biped = report["agents"]["/team_1/biped_2"]
    assert biped["distance_travelled_m"] == pytest.approx(0.98, abs=1e-6)
    assert biped["final_behavior"] == "WALKING" and report["agents"]["/team_1/uav"]["final_position"] is None
    assert (report["victims_found"], report["victims_total"], report["real_time_factor"]) == (1, 3, 0.5)
    assert written[2].name == "mission.png" and written[2].stat().st_size > 10_000


def test_a_diverged_simulation_gives_valid_json(tmp_path):
    scenario = load_scenario(DEFAULT_SCENARIO)
    rec = Recording()
    rec.add_odom("/team_1/biped_2", 0.0, (1.0, 2.0, 0.3))
    rec.add_odom("/team_1/biped_2", 0.2, (float("nan"), float("nan"), float("nan")))
    _, report_path, _ = write_report(tmp_path, RunOutcome(scenario, rec, sim_time=1.0, wall=1.0, exit_code=0))
    biped = json.loads(report_path.read_text(), parse_constant=lambda c: pytest.fail(f"{c} in report.json"))
    assert biped["agents"]["/team_1/biped_2"]["final_position"] is None


def test_summary_json_has_the_mission_figures_with_victim_times(tmp_path):
    from types import SimpleNamespace

    import numpy as np

    from urts_common.coverage_grid import NOT_FREE, SEEN, UNSEEN

    scenario = load_scenario(DEFAULT_SCENARIO)
    rec = Recording()
    first, second = scenario.victims[0].id, scenario.victims[1].id
    rec.add_detection(12.5, first, "/team_1/uav", (*scenario.victims[0].position, 0.0))
    rec.add_detection(30.0, second, "/team_1/uav", (*scenario.victims[1].position, 0.0))
    rec.add_served(61.25, first, "/team_1/biped_2")
    rec.add_served(70.0, first, "/team_1/biped_3")  # once only
    for t, name in [(0.0, "STANDING"), (5.0, "WALKING"), (9.0, "FALLEN"), (12.0, "RECOVERING"), (20.0, "FALLEN")]:
        rec.add_behavior("/team_1/biped_3", t, name)
    rec.lockstep_misses = 4
    values = np.full((200, 200), UNSEEN, dtype=np.int8)
    values[:100] = SEEN
    values[150:160, 150:160] = NOT_FREE
    rec.coverage = (values, 0.1, (0.0, 0.0))
    mission = SimpleNamespace(complete=False, coverage=0.5041, tasks_done=4, tasks_active=2, tasks_pending=1)
    written = write_report(
        tmp_path,
        RunOutcome(
            scenario,
            rec,
            sim_time=120.0,
            wall=400.0,
            exit_code=3,
            mission=mission,
            end_reason="reached 120 sim s before the mission completed",
        ),
    )
    summary = json.loads(written[0].read_text())
    assert written[0].name == "summary.json"
    assert (summary["complete"], summary["exit_code"], summary["coverage"]) == (False, 3, 0.5041)
    assert (summary["victims_found"], summary["victims_served"], summary["falls"]) == (2, 1, 2)
    assert (summary["lockstep_misses"], summary["real_time_factor"], summary["sim_time_s"], summary["wall_time_s"]) == (
        4,
        0.3,
        120.0,
        400.0,
    )
    by_id = {v["id"]: v for v in summary["victims"]}
    assert (by_id[first]["found_s"], by_id[first]["served_s"], by_id[first]["served_by"]) == (
        12.5,
        61.25,
        "/team_1/biped_2",
    )
    assert by_id[second]["served_s"] is None and by_id[scenario.victims[2].id]["found_s"] is None
    assert summary["end_reason"].startswith("reached 120")
    assert written[2].stat().st_size > 10_000  # mission.png with the area seen drawn


def test_summary_lists_each_lost_agent_and_where_its_tasks_went_when(tmp_path):
    from types import SimpleNamespace

    from urts_planning.core.tasks import TaskState as S
    from urts_planning.core.tasks import TaskType as T

    def stamped(t, **fields):
        sec = int(t)
        return SimpleNamespace(
            header=SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=round((t - sec) * 1e9))), **fields
        )

    def tasks(t, *rows):
        return stamped(t, tasks=[SimpleNamespace(id=i, type=k, state=s, agent=a, victim_id="") for i, k, s, a in rows])

    uav, b2, b3 = "/team_1/uav", "/team_1/biped_2", "/team_1/biped_3"
    rec = Recording()
    for msg in [
        tasks(0.5, ("sky", T.SEARCH, S.ACTIVE, uav), ("a", T.SEARCH, S.ACTIVE, b2), ("b", T.SEARCH, S.ACTIVE, b3)),
        tasks(
            1.0,
            ("sky", T.SEARCH, S.ACTIVE, uav),
            ("a", T.SEARCH, S.PREEMPTED, b2),
            ("b", T.SEARCH, S.ACTIVE, b3),
            ("rescue", T.RESCUE, S.ASSIGNED, b2),
            ("confirm", T.CONFIRM, S.ASSIGNED, uav),
        ),
        # a handover of one task while biped_2 keeps another is not its loss
        tasks(
            2.0,
            ("sky", T.SEARCH, S.ACTIVE, uav),
            ("a", T.SEARCH, S.ASSIGNED, b3),
            ("b", T.SEARCH, S.ACTIVE, b3),
            ("rescue", T.RESCUE, S.ACTIVE, b2),
            ("confirm", T.CONFIRM, S.ASSIGNED, uav),
        ),
        tasks(
            4.0,
            ("sky", T.SEARCH, S.DONE, uav),
            ("a", T.SEARCH, S.ASSIGNED, b3),
            ("b", T.SEARCH, S.ACTIVE, b3),
            ("rescue", T.RESCUE, S.ACTIVE, b2),
            ("confirm", T.CONFIRM, S.ACTIVE, uav),
        ),
        # biped_2 reports itself lost: its tasks go at once, in the message of the same stamp
        tasks(
            4.25,
            ("sky", T.SEARCH, S.DONE, uav),
            ("a", T.SEARCH, S.ASSIGNED, b3),
            ("b", T.SEARCH, S.ACTIVE, b3),
            ("rescue", T.RESCUE, S.ASSIGNED, b3),
            ("confirm", T.CONFIRM, S.ACTIVE, uav),
        ),
        # the UAV falls silent: its confirm waits for a UAV (none is left); it is lost for good 1.5 s later
        tasks(
            5.75,
            ("sky", T.SEARCH, S.DONE, uav),
            ("a", T.SEARCH, S.ASSIGNED, b3),
            ("b", T.SEARCH, S.ACTIVE, b3),
            ("rescue", T.RESCUE, S.ACTIVE, b3),
            ("confirm", T.CONFIRM, S.PREEMPTED, ""),
        ),
    ]:
        rec.on_tasks(msg)
    for t, health in [
        (0.5, ("OK", "OK", "OK")),
        (4.25, ("OK", "LOST", "OK")),
        (5.75, ("OK", "LOST", "OK")),
        (7.25, ("LOST", "FAILED", "OK")),
    ]:
        rec.on_mission(stamped(t, agents=[uav, b2, b3], agent_health=list(health)))
    summary = json.loads(
        write_report(tmp_path, RunOutcome(load_scenario(DEFAULT_SCENARIO), rec, sim_time=8.0, wall=20.0, exit_code=0))[
            0
        ].read_text()
    )
    assert summary["lost_agents"] == [
        {
            "agent": uav,
            "health": "LOST",
            "lost_s": 7.25,
            "released_s": 5.75,
            "tasks": [{"id": "confirm", "type": "CONFIRM", "reassigned_s": None, "to": None}],
        },
        {
            "agent": b2,
            "health": "LOST",
            "lost_s": 4.25,
            "released_s": 4.25,
            "tasks": [{"id": "rescue", "type": "RESCUE", "reassigned_s": 4.25, "to": b3}],
        },
    ]
