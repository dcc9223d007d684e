"""Allocator state machine: rescue preemption, dropouts, commander overrides (Section II.A, Remark 1)."""

import numpy as np
import pytest

from urts_planning.core.allocator import AllocatorConfig, TaskAllocator
from urts_planning.core.tasks import Agent, AgentType, Health, Task, TaskState, TaskType


def route(x0, x1, y):
    return np.array([[x, y, 0.0] for x in np.linspace(x0, x1, 11)])


@pytest.fixture
def team():
    """Two bipeds each on its own search route, and a UAV."""
    allocator = TaskAllocator(AllocatorConfig(status_timeout=3.0))
    allocator.add_agent(Agent("/team_1/biped_2", AgentType.BIPED, (0, 0, 0), speed=0.2, payload=1))
    allocator.add_agent(Agent("/team_1/biped_3", AgentType.BIPED, (0, 20, 0), speed=0.2, payload=1))
    allocator.add_agent(Agent("/team_1/uav", AgentType.UAV, (0, 10, 10), speed=4.0))
    allocator.add_task(
        Task("south", TaskType.SEARCH, waypoints=route(0, 20, 0), required_type=AgentType.BIPED, priority=1)
    )
    allocator.add_task(
        Task("north", TaskType.SEARCH, waypoints=route(0, 20, 20), required_type=AgentType.BIPED, priority=1)
    )
    allocator.add_task(
        Task("sky", TaskType.SEARCH, waypoints=route(0, 20, 10) + [0, 0, 10], required_type=AgentType.UAV, priority=1)
    )
    allocator.reassign()
    for name in allocator.agents:
        allocator.update_agent(name, 0.0, task_id=allocator.current_task(name).id, progress=0.2)
    return allocator


def heads(allocator):
    return {name: (t.id if (t := allocator.current_task(name)) else None) for name in allocator.agents}


def open_task_ids(allocator):
    return {t.id for t in allocator.tasks.values() if t.is_open}


def test_initial_assignment_is_the_nearest_route_and_becomes_active(team):
    assert heads(team) == {"/team_1/biped_2": "south", "/team_1/biped_3": "north", "/team_1/uav": "sky"}
    assert all(team.tasks[i].state == TaskState.ACTIVE for i in ("south", "north", "sky"))


def test_rescue_preempts_the_nearest_biped_and_its_search_comes_back(team):
    created = team.on_detection("v1", (15.0, 2.0, 0.0))
    assert team.on_detection("v1", (15.0, 2.0, 0.0)) == [] and team.on_detection("", (15.5, 2.2, 0.0)) == []
    rescue, confirm = (team.tasks[i] for i in created)
    team.reassign()
    assert rescue.agent == "/team_1/biped_2" and team.current_task("/team_1/biped_2") is rescue
    assert confirm.agent == "/team_1/uav"
    south = team.tasks["south"]
    assert south.state == TaskState.PREEMPTED and south.is_open  # re-queued, not lost
    assert "south" in team.queues["/team_1/biped_2"] or "south" in team.queues["/team_1/biped_3"]
    # the rescue is done: the search comes back, resuming where it stopped
    team.update_agent("/team_1/biped_2", 10.0, task_id=rescue.id, progress=0.5)
    assert rescue.state == TaskState.ACTIVE
    assert team.update_agent("/team_1/biped_2", 20.0, task_id=rescue.id, progress=1.0)
    team.reassign()
    assert rescue.state == TaskState.DONE and team.victims["v1"].rescued
    assert team.current_task("/team_1/biped_2").id == "south" and south.state == TaskState.ASSIGNED
    assert len(south.issued_waypoints()) < len(south.waypoints)  # the walked 20 % is not repeated
    team.update_agent("/team_1/biped_2", 21.0, task_id="south", progress=0.5)
    assert south.progress == pytest.approx(0.2 + 0.8 * 0.5)


def test_a_failed_agent_has_every_task_reassigned(team):
    team.on_detection("v1", (15.0, 2.0, 0.0))
    team.reassign()
    held = list(team.queues["/team_1/biped_2"])
    assert len(held) >= 2  # the rescue and its preempted search
    assert team.update_agent("/team_1/biped_2", 5.0, health=Health.FAILED)
    team.reassign()
    assert team.queues["/team_1/biped_2"] == []
    for task_id in held:
        assert team.tasks[task_id].agent == "/team_1/biped_3"  # the only other biped
    assert open_task_ids(team) == {t for q in team.queues.values() for t in q}  # nothing left unqueued


def test_silent_and_fallen_agents_drop_after_their_timeouts(team):
    team.update_agent("/team_1/biped_3", 1.0, health=Health.FALLEN)
    for name in team.agents:
        if name != "/team_1/uav":
            team.update_agent(name, 4.0)
    assert team.check_timeouts(4.0) == ["/team_1/uav"]  # silent since t = 0
    assert team.check_timeouts(5.5) == []
    team.update_agent("/team_1/biped_2", 6.0)  # not silent
    assert team.check_timeouts(6.5) == ["/team_1/biped_3"]  # fallen for more than 5 s
    team.reassign()
    assert team.tasks["sky"].agent == "" and team.tasks["sky"].is_open  # no UAV left: pending, kept
    assert team.tasks["north"].agent == "/team_1/biped_2"


def test_commander_add_cancel_pin(team):
    extra = team.add_task(Task("", TaskType.GET_SUPPLIES, goal=(0, 0, 0)))
    assert extra.startswith("get_supplies_")
    ok, _ = team.pin("north", "/team_1/biped_2")
    assert ok
    team.reassign()
    assert team.current_task("/team_1/biped_2").id == "north"  # the commander's word first
    assert team.tasks["north"].pinned and team.tasks["north"].agent == "/team_1/biped_2"
    assert not team.pin("sky", "/team_1/biped_2")[0]  # a biped cannot fly the UAV's route
    assert not team.pin("nope", "/team_1/biped_2")[0]
    ok, _ = team.cancel("north")
    assert ok and team.tasks["north"].state == TaskState.CANCELLED
    assert not team.cancel("north")[0]
    team.reassign()
    assert "north" not in {t for q in team.queues.values() for t in q}
    assert open_task_ids(team) == {t for q in team.queues.values() for t in q}


def test_mission_summary_counts(team):
    team.on_detection("v1", (15.0, 2.0, 0.0))
    team.reassign()
    summary = team.summary()
    assert summary["victims_found"] == 1 and summary["victims_rescued"] == 0
    # rescue and confirm preempted biped_2's and the UAV's searches; only biped_3 still works on its own
    assert summary["tasks_active"] == 1 and summary["tasks_pending"] == 0 and not summary["complete"]
    assert team.tasks["sky"].state == TaskState.PREEMPTED and team.tasks["sky"].agent == "/team_1/uav"
    assert summary["coverage"] == 0.0  # nothing seen reported yet (the sim's /coverage sets it)


def test_the_mission_is_complete_once_the_area_is_seen_and_every_found_victim_served(team):
    team.on_detection("v1", (15.0, 2.0, 0.0))
    team.reassign()
    team.coverage = 0.96
    assert team.summary()["coverage"] == 0.96 and not team.summary()["complete"]  # v1 waits
    rescue = team.current_task("/team_1/biped_2")
    assert rescue.type == TaskType.RESCUE
    team.update_agent("/team_1/biped_2", 30.0, payload=0, task_id=rescue.id, progress=1.0)
    assert team.summary()["victims_rescued"] == 1 and team.summary()["complete"]
    team.coverage = 0.94
    assert not team.summary()["complete"]  # below complete_coverage


def test_an_empty_biped_gets_supplies_at_its_depot_while_a_victim_waits(team):
    team.depots[0] = np.array([1.0, 1.0, 0.0])
    team.on_detection("v1", (15.0, 2.0, 0.0))
    team.reassign()
    first = team.current_task("/team_1/biped_2")
    team.update_agent("/team_1/biped_2", 30.0, payload=0, task_id=first.id, progress=1.0)
    team.reassign()
    assert not any(t.type == TaskType.GET_SUPPLIES for t in team.tasks.values())  # no victim waits: no errand
    team.on_detection("v2", (15.0, 18.0, 0.0))
    team.on_detection("v3", (5.0, 18.0, 0.0))
    team.reassign()
    fetch = team.current_task("/team_1/biped_2")
    assert fetch.type == TaskType.GET_SUPPLIES and fetch.pinned and np.allclose(fetch.goal, [1.0, 1.0, 0.0])
    assert team.current_task("/team_1/biped_3").type == TaskType.RESCUE  # the loaded biped rescues meanwhile
    team.reassign()
    assert sum(t.type == TaskType.GET_SUPPLIES for t in team.tasks.values()) == 1  # one errand, not one per event
    team.update_agent("/team_1/biped_2", 40.0, task_id=fetch.id, progress=1.0)
    team.reassign()
    assert fetch.state == TaskState.DONE and team.current_task("/team_1/biped_2").type == TaskType.RESCUE


def test_only_as_many_bipeds_fetch_supplies_as_victims_wait_the_nearest_to_the_depot_first(team):
    team.depots[0] = np.array([0.0, 18.0, 0.0])  # biped_3 stands at (0, 20), biped_2 at (0, 0)
    for name in ("/team_1/biped_2", "/team_1/biped_3"):
        team.update_agent(name, 1.0, payload=0)
    team.on_detection("v1", (15.0, 10.0, 0.0))
    team.reassign()
    errands = [t for t in team.tasks.values() if t.type == TaskType.GET_SUPPLIES]
    assert [t.agent for t in errands] == ["/team_1/biped_3"]  # one victim waits: one errand, the nearer biped
    team.on_detection("v2", (15.0, 2.0, 0.0))
    team.reassign()
    assert sorted(t.agent for t in team.tasks.values() if t.type == TaskType.GET_SUPPLIES) == [
        "/team_1/biped_2",
        "/team_1/biped_3",
    ]


def test_a_silent_agent_s_tasks_go_to_the_others_until_it_reports_again(team):
    held = list(team.queues["/team_1/biped_2"])
    for name in ("/team_1/biped_3", "/team_1/uav"):
        team.update_agent(name, 1.6)
    assert team.check_timeouts(1.4) == []  # status every 0.5 s: two missed are not silence
    assert team.check_timeouts(1.6) == ["/team_1/biped_2"] and team.check_timeouts(1.7) == []  # named once
    team.reassign()
    assert team.queues["/team_1/biped_2"] == [] and all(team.tasks[i].agent == "/team_1/biped_3" for i in held)
    assert not team.agents["/team_1/biped_2"].dropped  # not lost yet
    assert team.update_agent("/team_1/biped_2", 2.0)  # heard again: the queues are rebuilt with it
    team.reassign()
    assert team.queues["/team_1/biped_2"]


def test_a_fallen_agent_s_tasks_go_to_the_others_at_once_and_it_gets_work_when_it_is_up(team):
    assert team.update_agent("/team_1/biped_2", 1.0, health=Health.FALLEN)
    team.reassign()
    assert team.queues["/team_1/biped_2"] == [] and team.tasks["south"].agent == "/team_1/biped_3"
    assert team.update_agent("/team_1/biped_2", 2.0, health=Health.OK)
    team.reassign()
    assert team.current_task("/team_1/biped_2") is not None


def test_a_lost_biped_s_rescue_goes_to_the_other_biped_and_the_mission_completes_without_it(team):
    rescue_id, _ = team.on_detection("v1", (15.0, 2.0, 0.0))
    team.reassign()
    team.update_agent("/team_1/biped_2", 3.0, task_id=rescue_id, progress=0.3)
    assert team.tasks[rescue_id].state == TaskState.ACTIVE
    # its behaviour layer reports it lost: dropped in that update, every task it held goes to biped_3
    assert team.update_agent("/team_1/biped_2", 4.0, health=Health.LOST)
    team.reassign()
    assert team.agents["/team_1/biped_2"].dropped and team.current_task("/team_1/biped_3").id == rescue_id
    assert team.update_agent("/team_1/biped_2", 4.5, health=Health.OK) is False  # lost for good
    team.coverage = 0.96
    team.update_agent("/team_1/biped_3", 30.0, task_id=rescue_id, progress=1.0)
    assert team.summary()["complete"]  # no task of biped_2's waits for it


def test_a_lost_uav_s_tasks_wait_for_a_uav_and_do_not_hold_the_mission_up(team):
    rescue_id, confirm_id = team.on_detection("v1", (15.0, 2.0, 0.0))
    team.reassign()
    assert team.update_agent("/team_1/uav", 2.0, health=Health.LOST)
    team.reassign()
    assert team.tasks["sky"].agent == team.tasks[confirm_id].agent == ""  # no other agent can fly them
    assert team.tasks["sky"].is_open and team.tasks[confirm_id].is_open  # kept, for a UAV added later
    team.coverage = 0.96
    team.update_agent("/team_1/biped_2", 30.0, task_id=rescue_id, progress=1.0)
    assert team.summary()["complete"]
