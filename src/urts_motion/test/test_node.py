"""motion_planner over real DDS (loopback, its own domain): behaviour in, rolling reference out."""

import os
import time

import numpy as np
import pytest

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

rclpy = pytest.importorskip("rclpy")
from nav_msgs.msg import Odometry, Path  # noqa: E402
from support import free_domain_id  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory  # noqa: E402

from urts_common import conversions as cv  # noqa: E402
from urts_common import topics  # noqa: E402
from urts_common.frames import euler_from_quaternion  # noqa: E402
from urts_common.robots import BIPED_JOINT_NAMES  # noqa: E402
from urts_interfaces.msg import BehaviorState, MotionFailure, StepAdjustment, StepAdjustmentResult  # noqa: E402

#: Control periods (10 ms) between two planning odometry messages, as the sim publishes them
PLANNING_ODOM_PERIODS = round(topics.ODOM_THROTTLED_PERIOD_S / 0.01)


@pytest.fixture
def ros_context():
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(free_domain_id())
    context = rclpy.context.Context()
    yield context


def _run(context, namespace, behavior, points, msg_type, until, position=(0.0, 0.0, 0.0), target_yaw=0.0):
    """Publish ``behavior`` (latched) and the agent's odometry at ``position`` until ``until(got)``."""
    from rclpy.executors import SingleThreadedExecutor

    from urts_interfaces.msg import BehaviorState
    from urts_motion.node import MotionPlanner

    rclpy.init(context=context)
    try:
        planner = MotionPlanner(context=context, namespace=namespace)
        probe = rclpy.create_node("probe", namespace=namespace, context=context)
        got = {"reference": [], "footsteps": []}
        qos = topics.qos_profiles()
        probe.create_subscription(msg_type, topics.REFERENCE, got["reference"].append, qos["lockstep"])
        probe.create_subscription(Path, topics.FOOTSTEPS, got["footsteps"].append, qos["latched"])
        pub = probe.create_publisher(BehaviorState, topics.BEHAVIOR, qos["latched"])  # as the behavior node does
        odom_pub = probe.create_publisher(Odometry, topics.ODOM_PLANNING, qos["lockstep"])
        odom = cv.make_odometry(0.0, position, [0.0, 0.0, 0.0, 1.0], np.zeros(3), np.zeros(3))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(planner)
        executor.add_node(probe)
        msg = BehaviorState(
            behavior=behavior, name="test", supported=True, segment=cv.make_path(0.0, points), target_yaw=target_yaw
        )
        deadline = time.monotonic() + 20.0
        sent_at = None
        while time.monotonic() < deadline and not until(got):
            if pub.get_subscription_count() > 0 and (sent_at is None or time.monotonic() - sent_at > 2.0):
                pub.publish(msg)
                sent_at = time.monotonic()
            odom_pub.publish(odom)  # the planner waits for the agent's pose before it plans
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown()
        planner.destroy_node()
        probe.destroy_node()
        return got
    finally:
        rclpy.shutdown(context=context)


def _lockstep_biped(context, decisions, until, position=(0.0, 0.0), jitter_s=0.0, seed=0, requests=()):
    """A biped motion_planner in a fake lockstep: joints of t_k go out (its planning odometry too on that grid), and
    t_k+1 only once the latest reference reaches t_k+1 (as the controller's reference_lockstep holds the sim).
    ``decisions``: (stamp, BehaviorState), each published once the clock reaches its stamp, ``jitter_s`` of random
    wall sleep before each period. ``requests``: (stamp, move xy) step adjustments, sent at their stamp, and the
    clock held until their reply (as the controller does). Returns what the probe got and the last stamp."""
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from urts_motion.node import MotionPlanner

    rng = np.random.default_rng(seed)
    rclpy.init(context=context)
    try:
        planner = MotionPlanner(context=context, namespace="/team_1/biped_2")
        probe = rclpy.create_node("probe", namespace="/team_1/biped_2", context=context)
        got = {"reference": [], "footsteps": [], "failures": [], "results": []}
        qos = topics.qos_profiles()
        probe.create_subscription(JointTrajectory, topics.REFERENCE, got["reference"].append, qos["lockstep"])
        probe.create_subscription(
            StepAdjustmentResult, topics.STEP_ADJUSTMENT_RESULT, got["results"].append, qos["lockstep"]
        )
        request_pub = probe.create_publisher(StepAdjustment, topics.STEP_ADJUSTMENT_REQUEST, qos["lockstep"])
        requests = sorted(requests)
        probe.create_subscription(MotionFailure, topics.MOTION_FAILURE, got["failures"].append, qos["events"])
        probe.create_subscription(Path, topics.FOOTSTEPS, got["footsteps"].append, qos["latched"])
        behavior_pub = probe.create_publisher(BehaviorState, topics.BEHAVIOR, qos["latched"])
        odom_pub = probe.create_publisher(Odometry, topics.ODOM_PLANNING, qos["lockstep"])
        joints_pub = probe.create_publisher(JointState, topics.MEASUREMENT, qos["lockstep"])
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(planner)
        executor.add_node(probe)
        deadline = time.monotonic() + 60.0
        while (
            behavior_pub.get_subscription_count() == 0 or odom_pub.get_subscription_count() == 0
        ) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        queue = sorted(decisions, key=lambda d: d[0])
        k, sent, asked = 0, -1, None
        crouch = np.tile([0.0, 0.0, -0.3, 0.6, -0.3, 0.0], 2)
        while k * 0.01 <= until + 1e-9 and time.monotonic() < deadline:
            t = k * 0.01
            if sent < k:
                while queue and queue[0][0] <= t + 1e-9:
                    stamp, msg = queue.pop(0)
                    msg.header.stamp = cv.make_header(stamp, "map").stamp
                    behavior_pub.publish(msg)
                if jitter_s:
                    time.sleep(rng.uniform(0.0, jitter_s))
                joints_pub.publish(cv.make_joint_state(t, BIPED_JOINT_NAMES, position=crouch))
                if k % PLANNING_ODOM_PERIODS == 0:  # as the sim publishes it
                    odom_pub.publish(
                        cv.make_odometry(t, [*position, 0.3], [0.0, 0.0, 0.0, 1.0], np.zeros(3), np.zeros(3))
                    )
                if requests and requests[0][0] <= t + 1e-9:
                    request_pub.publish(cv.make_step_adjustment(t, t + 0.1, t + 0.01, requests.pop(0)[1]))
                    asked = t
                sent = k
            executor.spin_once(timeout_sec=0.05)
            replied = asked is None or any(abs(cv.seconds(r.header.stamp) - asked) < 1e-6 for r in got["results"])
            if (
                replied
                and got["reference"]
                and got["reference"][-1].points
                and cv.joint_trajectory_to_arrays(got["reference"][-1])[0][-1] >= t + 0.01 - 1e-9
            ):
                k += 1
        executor.shutdown()
        planner.destroy_node()
        probe.destroy_node()
        return got, k * 0.01
    finally:
        rclpy.shutdown(context=context)


def _walk(points, behavior=None, target_yaw=0.0):
    from urts_interfaces.msg import BehaviorState

    return BehaviorState(
        behavior=BehaviorState.WALKING if behavior is None else behavior,
        name="test",
        supported=True,
        segment=cv.make_path(0.0, points),
        target_yaw=target_yaw,
    )


def _samples(references):
    """{5 ms grid index: q} over every window; asserts that no sample changed once it was sent."""
    seen = {}
    for msg in references:
        times, q, _, _ = cv.joint_trajectory_to_arrays(msg)
        for t, row in zip(times, q):
            key = int(round(t / 0.005))
            assert key not in seen or np.array_equal(seen[key], row), f"the reference at {t:.3f} s changed"
            seen[key] = row
    return seen


def test_biped_streams_final_windows_of_a_walk_in_lockstep(ros_context):
    got, reached = _lockstep_biped(ros_context, [(0.3, _walk([[0.0, 0.0], [0.5, 0.0]]))], until=3.0)
    assert reached >= 3.0, "the lockstep stalled: the reference did not keep ahead of the clock"
    msg = got["reference"][-1]
    times, q, qd, qdd = cv.joint_trajectory_to_arrays(msg)
    assert list(msg.joint_names) == list(BIPED_JOINT_NAMES)
    assert q.shape[1] == 12 and qd.shape == q.shape and qdd.shape == q.shape
    assert times[-1] - times[0] <= 0.31  # a window, not the whole walk
    first = cv.joint_trajectory_to_arrays(got["reference"][0])[1][0]
    np.testing.assert_allclose(first, np.tile([0.0, 0.0, -0.3, 0.6, -0.3, 0.0], 2))  # the stand-up starts crouched
    _samples(got["reference"])
    assert len(got["footsteps"][-1].poses) >= 4


def test_biped_reference_is_the_same_however_late_the_inputs_come(ros_context):
    decisions = lambda: [(0.5, _walk([[0.0, 0.0], [0.6, 0.2]])), (2.2, _walk([[0.2, 0.0], [0.9, -0.3]]))]  # noqa: E731
    prompt, _ = _lockstep_biped(ros_context, decisions(), until=4.0)
    os.environ["ROS_DOMAIN_ID"] = str(free_domain_id())
    slow, _ = _lockstep_biped(rclpy.context.Context(), decisions(), until=4.0, jitter_s=0.02, seed=3)
    a, b = _samples(prompt["reference"]), _samples(slow["reference"])
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_a_step_adjustment_moves_the_reference_from_its_take_over_and_each_request_is_answered(ros_context):
    """The controller's requests (core.step_adjustment) over DDS: each gets a reply; one in a step's swing moves
    that landing once, and its window, in the reply and on ``reference``, keeps every sample handed out before its
    take-over (one period after the request) and changes the swing after it."""
    requests = [(round(1.5 + 0.05 * i, 2), (-0.02, 0.0)) for i in range(8)]
    got, reached = _lockstep_biped(ros_context, [(0.3, _walk([[0.0, 0.0], [1.5, 0.0]]))], until=2.5, requests=requests)
    assert reached >= 2.5, "the lockstep stalled"
    results = {round(cv.seconds(r.header.stamp), 2): r for r in got["results"]}
    assert sorted(results) == [stamp for stamp, _ in requests]
    moved = [r for r in results.values() if r.moved]
    assert moved and all(
        "in swing" in r.reason or "moved already" in r.reason for r in results.values() if not r.moved
    ), {stamp: r.reason for stamp, r in results.items()}
    first = min(moved, key=lambda r: cv.seconds(r.header.stamp))
    np.testing.assert_allclose(cv.vector3_to_array(first.move), [-0.02, 0.0, 0.0], atol=1e-9)
    times, q, _, _ = cv.joint_trajectory_to_arrays(first.reference)
    takes_over = cv.seconds(first.header.stamp) + 0.01
    assert times[0] == pytest.approx(takes_over)
    index = next(i for i, m in enumerate(got["reference"]) if m == first.reference)  # the same window on reference
    before = _samples(got["reference"][:index])
    keys = [int(round(t / 0.005)) for t in times]
    assert np.array_equal(before[keys[0]], q[0])  # continuous at the take-over
    assert any(not np.allclose(before[k], row) for k, row in zip(keys, q) if k in before)  # the swing goes elsewhere


def test_uav_streams_a_flying_reference(ros_context):
    from urts_interfaces.msg import BehaviorState

    got = _run(
        ros_context,
        "/team_1/uav",
        BehaviorState.FLYING,
        [[0.0, 0.0, 2.0], [4.0, 0.0, 2.0], [4.0, 3.0, 2.0]],
        MultiDOFJointTrajectory,
        lambda g: len(g["reference"]) >= 3,
        position=(0.0, 0.0, 2.0),
    )
    assert len(got["reference"]) >= 3
    times, pos, yaw, vel, yaw_rate, acc, yaw_acc = cv.uav_trajectory_to_arrays(got["reference"][-1])
    assert len(times) > 10 and pos.shape == (len(times), 3)
    assert np.all(np.linalg.norm(acc, axis=1) <= 1.5 + 1e-9)


def test_uav_take_off_climbs_in_place_and_look_around_turns_round(ros_context):
    from urts_interfaces.msg import BehaviorState

    climb = [[1.0, 2.0, 0.05], [1.0, 2.0, 3.0]]  # what the behaviour layer sends for TAKE_OFF
    got = _run(
        ros_context,
        "/team_1/uav",
        BehaviorState.TAKE_OFF,
        climb,
        MultiDOFJointTrajectory,
        lambda g: len(g["reference"]) >= 2,
        position=climb[0],
    )
    first = got["reference"][0].points[0].transforms[0].translation
    assert (first.x, first.y) == pytest.approx((1.0, 2.0)) and first.z == pytest.approx(0.05, abs=1e-3)
    rising = [p.velocities[0].linear.z for msg in got["reference"] for p in msg.points]
    assert max(rising) > 0.1 and min(rising) >= -1e-9  # straight up, never down

    rclpy_context = rclpy.context.Context()
    got = _run(
        rclpy_context,
        "/team_1/uav",
        BehaviorState.UAV_LOOK_AROUND,
        [],
        MultiDOFJointTrajectory,
        lambda g: len(g["reference"]) >= 3,
    )
    rates = [p.velocities[0].angular.z for msg in got["reference"] for p in msg.points]
    assert max(rates) > 0.1  # turning (from the yaw at start, without odom 0)


def test_uav_yaw_stays_on_one_branch_after_a_look_around(ros_context):
    from urts_interfaces.msg import BehaviorState
    from urts_motion.core.flight import turn_in_place
    from urts_motion.node import MotionPlanner

    rclpy.init(context=ros_context)
    try:
        planner = MotionPlanner(context=ros_context, namespace="/team_1/uav")
        planner.odom = cv.make_odometry(0.0, [1.0, 1.0, 5.0], [0.0, 0.0, 0.0, 1.0], np.zeros(3), np.zeros(3))
        planner.uav.plan = turn_in_place([1.0, 1.0, 5.0], 0.0, 2.0 * np.pi)  # just turned round: reference yaw 2 pi
        segment = cv.make_path(0.0, [[1.0, 1.0, 5.0], [6.0, 1.0, 5.0]])
        planner._on_behavior(
            BehaviorState(behavior=BehaviorState.FLYING, name="FLYING", supported=True, segment=segment)
        )
        assert planner.uav.plan.yaw[0] == pytest.approx(2.0 * np.pi)  # not 0: no 2 pi step for the yaw integral
        planner.destroy_node()
    finally:
        rclpy.shutdown(context=ros_context)


def test_biped_turning_in_place_gets_a_stepping_reference(ros_context):
    from urts_interfaces.msg import BehaviorState

    turn = _walk([], BehaviorState.TURNING, target_yaw=np.pi / 2)  # TURNING carries no path, only the heading
    got, _ = _lockstep_biped(ros_context, [(1.0, turn)], until=1.8, position=(1.0, 1.0))
    footsteps = got["footsteps"][-1]
    feet = cv.path_to_array(footsteps)
    assert len(feet) >= 6 and np.abs(feet[:, :2] - [1.0, 1.0]).max() < 0.2  # stepping on the spot
    last_yaw = euler_from_quaternion(cv.quaternion_to_array(footsteps.poses[-1].pose.orientation))[2]
    assert last_yaw == pytest.approx(np.pi / 2, abs=0.05)  # and ending turned to the target heading


def test_a_decision_without_a_footstep_plan_is_reported_to_the_behaviour_layer(ros_context):
    """A walk onto a path 3 m beside the feet has no safe first step: the planner says so on ``motion_failure``
    with the decision's stamp and the footstep planner's code (the behaviour layer drops the plan at once), and
    the robot goes on standing (the lockstep never stalls)."""
    far = _walk([[0.0, 3.0]])
    got, reached = _lockstep_biped(ros_context, [(0.5, far)], until=1.5)
    assert reached >= 1.5
    assert len(got["failures"]) == 1, got["failures"]
    failure = got["failures"][0]
    assert cv.seconds(failure.decided_at) == pytest.approx(0.5, abs=1e-9) and failure.behavior == "test"
    assert failure.code == MotionFailure.NO_SAFE_FOOTHOLD and "no safe foothold" in failure.reason
