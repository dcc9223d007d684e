"""The behavior node alone over real DDS: the test plays the sim (clock, odom), the ground station (task),
the path planner (plan) and the motion planner (references), and checks behavior, status and replan topics."""

import numpy as np
import pytest
from behavior_dds import open_quiet_world, start_node, stop_node
from nav_msgs.msg import Path
from std_msgs.msg import Empty
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from urts_common import topics
from urts_common.conversions import make_motion_failure, make_path, make_point, path_to_array, seconds
from urts_interfaces.msg import AgentStatus, BehaviorState, MotionFailure, Task

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

NS = "/team_1/biped_2"


@pytest.fixture
def world():
    w = open_quiet_world(NS)
    proc = start_node("urts_behavior.node", "behavior", w.domain_id, NS)
    qos = topics.qos_profiles()
    w.states, w.status, w.status_all, w.replans = [], [], [], []
    w.node.create_subscription(BehaviorState, f"{NS}/{topics.BEHAVIOR}", w.states.append, qos["latched"])
    w.node.create_subscription(AgentStatus, f"{NS}/{topics.STATUS}", w.status.append, qos["events"])
    w.node.create_subscription(AgentStatus, topics.AGENT_STATUS_ALL, w.status_all.append, qos["events"])
    w.node.create_subscription(Empty, f"{NS}/{topics.REPLAN}", w.replans.append, qos["events"])
    w.task_pub = w.node.create_publisher(Task, f"{NS}/{topics.TASK}", qos["latched"])
    w.plan_pub = w.node.create_publisher(Path, f"{NS}/{topics.PLAN}", qos["latched"])
    reference_pub = w.node.create_publisher(JointTrajectory, f"{NS}/{topics.REFERENCE}", qos["sensor"])
    w.extra_step = lambda t: reference_pub.publish(JointTrajectory())  # the motion planner's stream
    yield w
    w.close()
    output = stop_node(proc)
    assert "Traceback" not in output, output


def names(w):
    return [s.name for s in w.states]


def latest(w, name):
    return [s for s in w.states if s.name == name][-1]


def test_rescue_walk_turn_deliver_then_no_path_and_lost_control(world):
    w = world
    assert w.advance_until(lambda: names(w), 30.0) < 30.0, "no behaviour from the node"
    assert names(w)[0] == "STANDING"
    assert w.wait_matched(w.plan_pub)

    w.task_pub.publish(
        Task(id="r1", type=Task.TYPE_RESCUE, state=Task.STATE_ASSIGNED, agent=NS, goal=make_point([1.0, 1.0, 0.0]))
    )
    # a 135 deg corner at (2, 0): beyond the 120 deg a walk turns through
    w.plan_pub.publish(make_path(w.sim_time, np.array([[0, 0], [1, 0], [2, 0], [1.5, 0.5], [1, 1]], float)))
    assert w.advance_until(lambda: "WALKING" in names(w), 10.0) < 10.0, names(w)
    walk = latest(w, "WALKING")
    assert walk.category == BehaviorState.CATEGORY_MOVING and walk.supported
    np.testing.assert_allclose(path_to_array(walk.segment)[-1], [2, 0, 0], atol=1e-9)

    w.position[:2] = (2.0, 0.0)  # the agent walked to the corner
    assert w.advance_until(lambda: "TURNING" in names(w), 5.0) < 5.0, names(w)
    turn = latest(w, "TURNING")
    assert turn.target_yaw == pytest.approx(3 * np.pi / 4) and len(turn.segment.poses) == 0
    w.yaw = 3 * np.pi / 4
    assert w.advance_until(lambda: names(w).count("WALKING") == 2, 5.0) < 5.0, names(w)
    np.testing.assert_allclose(path_to_array(latest(w, "WALKING").segment)[-1], [1, 1, 0], atol=1e-9)

    w.position[:2] = (1.03, 0.97)
    assert w.advance_until(lambda: "PUT_SUPPLIES" in names(w), 5.0) < 5.0, names(w)
    assert latest(w, "PUT_SUPPLIES").category == BehaviorState.CATEGORY_ACTION
    assert w.advance_until(lambda: names(w)[-1] == "STANDING", 6.0) < 6.0, names(w)
    # (re-entering STANDING when the task arrives republishes it with the task id: collapse repeats)
    sequence = [n for k, n in enumerate(names(w)) if k == 0 or n != names(w)[k - 1]]
    assert sequence == ["STANDING", "WALKING", "TURNING", "WALKING", "PUT_SUPPLIES", "STANDING"]
    w.advance(1.0)  # one more periodic status
    done = w.status_all[-1]
    assert (done.agent, done.behavior, done.task_id, done.payload) == (NS, "STANDING", "r1", 0)
    assert done.task_progress == pytest.approx(1.0) and done.health == AgentStatus.HEALTH_OK
    assert done.pose.position.x == pytest.approx(1.03) and w.status and w.status[-1].task_id == "r1"

    w.task_pub.publish(
        Task(
            id="g1", type=Task.TYPE_GET_SUPPLIES, state=Task.STATE_ASSIGNED, agent=NS, goal=make_point([5.0, 5.0, 0.0])
        )
    )
    w.advance(0.5)
    w.plan_pub.publish(make_path(w.sim_time, np.zeros((0, 2))))  # the planner found no path
    assert w.advance_until(lambda: names(w)[-1] == "NO_PATH" and w.replans, 5.0) < 5.0, names(w)

    w.odom_on = False  # measurements stop
    assert w.advance_until(lambda: names(w)[-1] == "LOST_CONTROL", 3.0) < 3.0, names(w)
    w.advance(0.6)
    assert w.status_all[-1].health == AgentStatus.HEALTH_LOST


def test_a_motion_failure_of_the_running_walk_drops_its_plan_and_asks_for_another_at_once(world):
    """The motion planner's report (urts_interfaces/MotionFailure) of the decision the node stamped: NO_PATH and a
    replan within a sim second, not after the segment's 10 s + budget; a report of an older decision is stale."""
    w = world
    assert w.advance_until(lambda: names(w), 30.0) < 30.0, "no behaviour from the node"
    failure_pub = w.node.create_publisher(
        MotionFailure, f"{NS}/{topics.MOTION_FAILURE}", topics.qos_profiles()["events"]
    )
    assert w.wait_matched(w.plan_pub) and w.wait_matched(failure_pub)
    w.task_pub.publish(
        Task(id="r1", type=Task.TYPE_RESCUE, state=Task.STATE_ASSIGNED, agent=NS, goal=make_point([3.0, 0.0, 0.0]))
    )
    w.plan_pub.publish(make_path(w.sim_time, np.array([[0, 0], [1.5, 0], [3, 0]], float)))
    assert w.advance_until(lambda: "WALKING" in names(w), 10.0) < 10.0, names(w)
    walk = latest(w, "WALKING")

    def report(decided_at):
        failure_pub.publish(
            make_motion_failure(w.sim_time, decided_at, "WALKING", MotionFailure.NO_SAFE_FOOTHOLD, "no safe foothold")
        )

    report(seconds(walk.header.stamp) - 0.5)  # an older decision's
    w.advance(1.0)
    assert names(w)[-1] == "WALKING" and not w.replans, names(w)
    report(seconds(walk.header.stamp))
    assert w.advance_until(lambda: names(w)[-1] == "NO_PATH" and w.replans, 1.0) < 1.0, names(w)


def test_uav_takes_off_flies_its_search_route_and_hovers():
    ns = "/team_1/uav"
    w = open_quiet_world(ns, position=(0.0, 0.0, 0.0))
    proc = start_node("urts_behavior.node", "behavior", w.domain_id, ns)
    try:
        qos = topics.qos_profiles()
        states, status = [], []
        w.node.create_subscription(BehaviorState, f"{ns}/{topics.BEHAVIOR}", states.append, qos["latched"])
        w.node.create_subscription(AgentStatus, topics.AGENT_STATUS_ALL, status.append, qos["events"])
        task_pub = w.node.create_publisher(Task, f"{ns}/{topics.TASK}", qos["latched"])
        reference_pub = w.node.create_publisher(MultiDOFJointTrajectory, f"{ns}/{topics.REFERENCE}", qos["sensor"])
        w.extra_step = lambda t: reference_pub.publish(MultiDOFJointTrajectory())
        seen = lambda: [s.name for s in states]  # noqa: E731
        assert w.advance_until(lambda: seen() == ["LANDED"] and task_pub.get_subscription_count(), 30.0) < 30.0

        route = [[0.0, 0.0, 3.0], [4.0, 0.0, 3.0], [4.0, 2.0, 3.0]]  # lawnmower leg at the search altitude
        task_pub.publish(
            Task(
                id="s1",
                type=Task.TYPE_SEARCH,
                state=Task.STATE_ASSIGNED,
                agent=ns,
                waypoints=[make_point(p) for p in route],
            )
        )
        assert w.advance_until(lambda: "TAKE_OFF" in seen(), 5.0) < 5.0, seen()
        climb = path_to_array(states[-1].segment)
        np.testing.assert_allclose(climb, [[0, 0, 0], [0, 0, 3]], atol=1e-9)  # straight up to the route's altitude
        w.position[2] = 3.0
        assert w.advance_until(lambda: "FLYING" in seen(), 5.0) < 5.0, seen()
        np.testing.assert_allclose(path_to_array(states[-1].segment)[-1], route[-1], atol=1e-9)
        w.position[:] = route[1]
        w.advance(0.5)
        assert seen()[-1] == "FLYING"  # a waypoint on the way is not the end
        w.position[:] = route[2]
        assert w.advance_until(lambda: seen()[-1] == "HOVERING", 5.0) < 5.0, seen()
        w.advance(1.0)
        last = status[-1]
        assert (last.agent_type, last.task_id, last.behavior) == (AgentStatus.TYPE_UAV, "s1", "HOVERING")
        assert last.task_progress == pytest.approx(1.0)
    finally:
        w.close()
        output = stop_node(proc)
    assert "Traceback" not in output, output
