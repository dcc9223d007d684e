"""When a run ends and with which exit code (issue 11, item 1), without DDS."""

from types import SimpleNamespace

from urts_bringup.mission_end import EXIT_COMPLETE, EXIT_INCOMPLETE, mission_end

AGENTS = ["/team_1/uav", "/team_1/biped_2", "/team_1/biped_3"]


def mission(complete=False, found=2, served=1, health=("OK", "OK", "OK")):
    return SimpleNamespace(
        complete=complete, victims_found=found, victims_rescued=served, agents=AGENTS, agent_health=list(health)
    )


def test_a_complete_mission_ends_with_exit_0_even_before_the_duration():
    end = mission_end(mission(complete=True), 80.0, 200.0)
    assert end.code == EXIT_COMPLETE == 0 and "complete at 80.0" in end.reason


def test_a_mission_still_going_does_not_end_until_the_duration_then_exit_3():
    assert mission_end(mission(), 80.0, 200.0) is None
    assert mission_end(None, 80.0, 200.0) is None  # no /mission yet
    end = mission_end(mission(), 200.0, 200.0)
    assert end.code == EXIT_INCOMPLETE == 3 and "before the mission completed" in end.reason


def test_no_biped_left_for_a_waiting_victim_ends_it_with_exit_3():
    end = mission_end(mission(health=("OK", "FAILED", "LOST")), 50.0, 200.0)
    assert end.code == EXIT_INCOMPLETE and "no biped" in end.reason
    # fallen is not gone (it may recover), and with every victim served the UAV alone may still finish
    assert mission_end(mission(health=("OK", "FALLEN", "FAILED")), 50.0, 200.0) is None
    assert mission_end(mission(served=2, health=("OK", "FAILED", "FAILED")), 50.0, 200.0) is None


def test_every_agent_gone_ends_it_with_exit_3():
    end = mission_end(mission(served=2, health=("LOST", "FAILED", "FAILED")), 50.0, 200.0)
    assert end.code == EXIT_INCOMPLETE and "every agent" in end.reason
