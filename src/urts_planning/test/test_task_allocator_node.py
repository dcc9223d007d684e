"""task_allocator over real DDS: search tasks from /map, rescue preemption, dropout reassigned within 2 s sim time."""

import numpy as np
import pytest
from planning_dds import SimClockProbe, start_node, stop_node
from support import free_domain_id

from urts_common import topics
from urts_common.conversions import make_occupancy_grid, make_pose
from urts_interfaces.msg import AgentStatus, TargetDetection, TargetDetectionArray, Task, TaskArray
from urts_interfaces.srv import ManageTask

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

AGENTS = ["/team_1/uav", "/team_1/biped_2", "/team_1/biped_3", "/team_2/uav", "/team_2/biped_2"]


@pytest.fixture
def graph():
    domain = free_domain_id()
    proc = start_node(
        "urts_planning.task_allocator_node",
        "task_allocator",
        domain,
        params={"agents": AGENTS, "status_timeout": 3.0, "period": 0.25},
    )
    # twice real time at most: the allocator judges silence in sim time (1.5 s), and a probe that races ahead of a
    # starved allocator process makes heartbeats look late
    probe = SimClockProbe(domain, real_time_factor=2.0)
    qos = topics.qos_profiles()
    seen = {"tasks": None, "agent": {}}
    probe.node.create_subscription(TaskArray, topics.TASKS, lambda m: seen.__setitem__("tasks", m), qos["latched"])
    for name in AGENTS:
        probe.node.create_subscription(
            Task, f"{name}/task", lambda m, n=name: seen["agent"].__setitem__(n, m), qos["latched"]
        )
    probe.map_pub = probe.node.create_publisher(
        type(make_occupancy_grid(0.0, np.zeros((1, 1)), 1.0)), topics.MAP, qos["map"]
    )
    probe.status_pub = probe.node.create_publisher(AgentStatus, topics.AGENT_STATUS_ALL, qos["events"])
    probe.detect_pub = probe.node.create_publisher(TargetDetectionArray, topics.DETECTIONS, qos["detections"])
    probe.seen = seen
    yield probe
    probe.close()
    output = stop_node(proc)
    assert "Traceback" not in output and "leaked" not in output, output


def status(name, health=AgentStatus.HEALTH_OK, task_id="", progress=0.0, position=(5.0, 5.0, 0.0)):
    kind = AgentStatus.TYPE_UAV if name.endswith("/uav") else AgentStatus.TYPE_BIPED
    return AgentStatus(
        agent=name,
        agent_type=kind,
        pose=make_pose(position),
        health=health,
        task_id=task_id,
        task_progress=progress,
        payload=0 if kind == AgentStatus.TYPE_UAV else 1,
    )


def tasks_by_id(probe):
    return {t.id: t for t in probe.seen["tasks"].tasks} if probe.seen["tasks"] else {}


def test_allocation_preemption_and_dropout_over_dds(graph):
    probe = graph
    grid = np.zeros((300, 400), np.int8)
    grid[100:140, 150:170] = 100  # one building
    probe.map_pub.publish(make_occupancy_grid(0.0, grid, 0.1))
    failed, reporting = set(), {}

    def heartbeat(t):  # every agent reports twice a sim second; a failed one stops
        if int(round(t / 0.05)) % 10 == 0:
            for name in AGENTS:
                if name not in failed:
                    current = probe.seen["agent"].get(name)
                    probe.status_pub.publish(
                        status(name, task_id=current.id if current else "", progress=reporting.get(name, 0.0))
                    )

    def all_busy():
        return len(probe.seen["agent"]) == len(AGENTS) and all(m.id for m in probe.seen["agent"].values())

    ok = probe.advance_until(lambda: all_busy() and len(tasks_by_id(probe)) == 5, 20.0, on_step=heartbeat)
    assert ok < 20.0, "no search tasks for every agent"
    heads = {n: m.id for n, m in probe.seen["agent"].items()}
    assert sorted(heads.values()) == sorted(tasks_by_id(probe))  # one search task each
    uav_task = probe.seen["agent"]["/team_1/uav"]
    assert uav_task.type == Task.TYPE_SEARCH and all(abs(p.z - 10.0) < 1e-9 or p.z > 10.0 for p in uav_task.waypoints)

    # a victim near team 1's bipeds: a rescue preempts one biped, a confirm one UAV
    probe.detect_pub.publish(TargetDetectionArray(detections=[TargetDetection(victim_id="v1", agent="/team_1/uav")]))
    probe.detect_pub.publish(TargetDetectionArray(detections=[TargetDetection(victim_id="v1", agent="/team_1/uav")]))
    probe.advance_until(
        lambda: any(t.type == Task.TYPE_RESCUE for t in tasks_by_id(probe).values()), 5.0, on_step=heartbeat
    )
    tasks = tasks_by_id(probe)
    rescue = [t for t in tasks.values() if t.type == Task.TYPE_RESCUE]
    assert len(rescue) == 1 and rescue[0].agent.startswith("/team_") and "biped" in rescue[0].agent
    rescuer = rescue[0].agent
    probe.advance_until(lambda: probe.seen["agent"][rescuer].type == Task.TYPE_RESCUE, 5.0, on_step=heartbeat)
    assert probe.seen["agent"][rescuer].type == Task.TYPE_RESCUE
    preempted = heads[rescuer]
    assert tasks_by_id(probe)[preempted].state in (Task.STATE_PREEMPTED, Task.STATE_ASSIGNED)  # kept, re-queued
    assert tasks_by_id(probe)[preempted].agent  # still in someone's queue

    # the rescuer fails: all its tasks go to other bipeds within 2 s of sim time
    held = {t.id for t in tasks_by_id(probe).values() if t.agent == rescuer}
    failed.add(rescuer)
    probe.status_pub.publish(status(rescuer, health=AgentStatus.HEALTH_FAILED))

    def reassigned():
        tasks = tasks_by_id(probe)
        return all(tasks[i].agent not in ("", rescuer) for i in held)

    took = probe.advance_until(reassigned, 2.0, step=0.05, on_step=heartbeat)
    assert took <= 2.0, f"tasks {held} not reassigned within 2 s sim time"
    assert all("biped" in tasks_by_id(probe)[i].agent for i in held)

    # the commander cancels a task through the service
    client = probe.node.create_client(ManageTask, topics.MANAGE_TASK)
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(ManageTask.Request(operation=ManageTask.Request.CANCEL, task=Task(id=preempted)))
    probe.advance_until(future.done, 10.0, on_step=heartbeat)
    assert future.result().success, future.result().message
    probe.advance_until(lambda: tasks_by_id(probe)[preempted].state == Task.STATE_CANCELLED, 5.0, on_step=heartbeat)
    assert tasks_by_id(probe)[preempted].state == Task.STATE_CANCELLED
    bad = client.call_async(
        ManageTask.Request(operation=ManageTask.Request.PIN, task=Task(id="nope", agent="/team_1/uav"))
    )
    probe.advance_until(bad.done, 10.0, on_step=heartbeat)
    assert not bad.result().success and "nope" in bad.result().message
