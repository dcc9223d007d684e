"""Decision layer end to end over real DDS: path_planner + behavior + motion_planner for one biped.

The test plays the ground station (a rescue task), the map, and a kinematic
stand-in for controller and sim (odom moved along the walking segment at a
fixed speed, standing still otherwise). Checked on the topics: task ->
walking (a segment from the planner's plan, references from the motion
planner) -> arrival -> put-supplies -> standing, with the status the ground
station sees.
"""

import numpy as np
import pytest
from behavior_dds import open_quiet_world, start_node, stop_node

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

NS = "/team_1/biped_2"
NODES = {"path_planner": "urts_planning.path_planner_node", "motion_planner": "urts_motion.node"}

WALK_SPEED = 0.5  # m/s of the kinematic stand-in
PUT_SUPPLIES_S = 1.0  # shorter than the default 3 s: the test is about the order, not the duration
# The probe seeing every node does not mean the nodes see each other: a process that starts after another learns
# of it at that one's next participant announcement (Fast DDS: every 3 s; up to 2.8 s measured here). Task, plan
# and behaviour are latched, so nothing is lost; the wait keeps the timed part of the test clear of discovery.
DISCOVERY_SETTLE_S = 4.0


@pytest.fixture
def graph():
    from nav_msgs.msg import OccupancyGrid
    from trajectory_msgs.msg import JointTrajectory

    from urts_common import topics
    from urts_interfaces.msg import AgentStatus, BehaviorState, Task

    w = open_quiet_world(NS, position=(1.0, 1.0, 0.3))
    procs = [
        start_node("urts_behavior.node", "behavior", w.domain_id, NS, {"put_supplies_s": PUT_SUPPLIES_S}),
        start_node(NODES["path_planner"], "path_planner", w.domain_id, NS),
        start_node(NODES["motion_planner"], "motion_planner", w.domain_id, NS),
    ]
    qos = topics.qos_profiles()
    w.states, w.status, w.references = [], [], []
    w.node.create_subscription(BehaviorState, f"{NS}/{topics.BEHAVIOR}", w.states.append, qos["latched"])
    w.node.create_subscription(AgentStatus, topics.AGENT_STATUS_ALL, w.status.append, qos["events"])
    w.node.create_subscription(
        JointTrajectory,
        f"{NS}/{topics.REFERENCE}",
        lambda m: w.references.append((w.states[-1].name if w.states else "", m)),
        qos["sensor"],
    )
    w.map_pub = w.node.create_publisher(OccupancyGrid, topics.MAP, qos["map"])
    w.task_pub = w.node.create_publisher(Task, f"{NS}/{topics.TASK}", qos["latched"])
    yield w
    w.close()
    outputs = [stop_node(p) for p in procs]
    for out in outputs:
        assert "Traceback" not in out, out


def walk_along_segment(w, step):
    """The stand-in for controller + sim: walk the current WALKING segment's poses in order."""
    from urts_common.conversions import path_to_array

    if not w.states or w.states[-1].name != "WALKING":
        return
    points = path_to_array(w.states[-1].segment)
    target = points[-1, :2]
    for p in points[:, :2]:  # the first pose still ahead of the agent
        if np.dot(p - w.position[:2], target - w.position[:2]) > 0 and np.linalg.norm(p - w.position[:2]) > 1e-6:
            target = p
            break
    delta = target - w.position[:2]
    dist = float(np.linalg.norm(delta))
    move = min(dist, WALK_SPEED * step)
    if dist > 1e-9:
        w.position[:2] += delta / dist * move
        w.yaw = float(np.arctan2(delta[1], delta[0]))


def test_task_walking_arrival_put_supplies_standing(graph):
    from urts_common.conversions import make_occupancy_grid, make_point, path_to_array
    from urts_interfaces.msg import AgentStatus, BehaviorState, Task

    w = graph
    names = lambda: [s.name for s in w.states]  # noqa: E731
    w.map_pub.publish(make_occupancy_grid(0.0, np.zeros((60, 60), np.int8), 0.1))  # 6 m x 6 m, free
    # Nodes that plan in wall time (OMPL, the walking pattern) get wall time: the clock runs at real time.
    w.real_time_factor = 1.0
    plan_topic = f"{NS}/plan"
    up = lambda: (
        names()
        and w.task_pub.get_subscription_count() >= 2  # noqa: E731
        and w.planning_odom_pub.get_subscription_count() >= 1
        and w.throttled_odom_pub.get_subscription_count() >= 2
        and w.map_pub.get_subscription_count() >= 1
        and w.node.count_publishers(plan_topic) >= 1
        and w.node.count_subscribers(plan_topic) >= 1
    )
    assert w.advance_until(up, 40.0) < 40.0, "behavior, path_planner and motion_planner did not come up"
    w.advance(DISCOVERY_SETTLE_S)  # the nodes find each other; the map and odom reach the planner

    step = 0.05
    w.extra_step = lambda t: walk_along_segment(w, step)
    w.task_pub.publish(
        Task(
            id="r1",
            type=Task.TYPE_RESCUE,
            state=Task.STATE_ASSIGNED,
            agent=NS,
            goal=make_point([3.5, 1.0, 0.0]),
            priority=1.0,
        )
    )
    assert w.advance_until(lambda: "WALKING" in names(), 20.0, step) < 20.0, names()
    walking = [s for s in w.states if s.name == "WALKING"][0]
    assert walking.task_id == "r1" and walking.category == BehaviorState.CATEGORY_MOVING
    segment = path_to_array(walking.segment)
    assert len(segment) >= 2 and np.linalg.norm(segment[-1, :2] - [3.5, 1.0]) < 0.2  # the planner's path

    assert w.advance_until(lambda: "PUT_SUPPLIES" in names(), 30.0, step) < 30.0, names()
    assert np.linalg.norm(w.position[:2] - [3.5, 1.0]) < 0.3  # it put them down at the victim
    walk_refs = [m for state, m in w.references if state == "WALKING"]
    assert walk_refs, "no reference from the motion planner while walking"
    assert len(walk_refs[-1].joint_names) == 12 and len(walk_refs[-1].points) > 1

    assert w.advance_until(lambda: names()[-1] == "STANDING" and "PUT_SUPPLIES" in names(), 10.0, step) < 10.0
    order = [n for k, n in enumerate(names()) if k == 0 or n != names()[k - 1]]
    assert order[-3:] == ["WALKING", "PUT_SUPPLIES", "STANDING"], order
    assert "NO_PATH" not in order and "LOST_CONTROL" not in order, order
    w.advance(1.0)
    final = w.status[-1]
    assert (final.agent, final.behavior, final.task_id, final.payload) == (NS, "STANDING", "r1", 0)
    assert final.task_progress == pytest.approx(1.0) and final.health == AgentStatus.HEALTH_OK
