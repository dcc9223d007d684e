"""motion_planner over real DDS (loopback, its own domain): behaviour in, rolling reference out."""
import os
import time
from contextlib import contextmanager

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from nav_msgs.msg import Odometry, Path  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory  # noqa: E402

from support import free_domain_id  # noqa: E402
from urts_common import conversions as cv  # noqa: E402
from urts_common import topics  # noqa: E402
from urts_common.frames import euler_from_quaternion  # noqa: E402
from urts_common.robots import BIPED_JOINT_NAMES  # noqa: E402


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
        odom_pub = probe.create_publisher(Odometry, topics.ODOM, qos["sensor"])
        odom = cv.make_odometry(0.0, position, [0.0, 0.0, 0.0, 1.0], np.zeros(3), np.zeros(3))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(planner)
        executor.add_node(probe)
        msg = BehaviorState(behavior=behavior, name="test", supported=True, segment=cv.make_path(0.0, points),
                            target_yaw=target_yaw)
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


def test_biped_streams_a_rolling_joint_reference(ros_context):
    from urts_interfaces.msg import BehaviorState

    got = _run(ros_context, "/team_1/biped_2", BehaviorState.WALKING, [[0.0, 0.0], [0.5, 0.0]], JointTrajectory,
               lambda g: len(g["reference"]) >= 3 and g["footsteps"])
    assert len(got["reference"]) >= 3
    msg = got["reference"][-1]
    times, q, qd, qdd = cv.joint_trajectory_to_arrays(msg)
    assert list(msg.joint_names) == list(BIPED_JOINT_NAMES)
    assert q.shape[1] == 12 and qd.shape == q.shape and qdd.shape == q.shape
    assert 1.4 <= times[-1] - times[0] <= 1.6  # a window (the biped default), not the whole walk
    assert np.all(np.diff(times) > 0)
    assert len(got["footsteps"][-1].poses) >= 4


def test_uav_streams_a_flying_reference(ros_context):
    from urts_interfaces.msg import BehaviorState

    got = _run(ros_context, "/team_1/uav", BehaviorState.FLYING, [[0.0, 0.0, 2.0], [4.0, 0.0, 2.0], [4.0, 3.0, 2.0]],
               MultiDOFJointTrajectory, lambda g: len(g["reference"]) >= 3, position=(0.0, 0.0, 2.0))
    assert len(got["reference"]) >= 3
    times, pos, yaw, vel, yaw_rate, acc, yaw_acc = cv.uav_trajectory_to_arrays(got["reference"][-1])
    assert len(times) > 10 and pos.shape == (len(times), 3)
    assert np.all(np.linalg.norm(acc, axis=1) <= 1.5 + 1e-9)


def test_uav_take_off_climbs_in_place_and_look_around_turns_round(ros_context):
    from urts_interfaces.msg import BehaviorState

    climb = [[1.0, 2.0, 0.05], [1.0, 2.0, 3.0]]  # what the behaviour layer sends for TAKE_OFF
    got = _run(ros_context, "/team_1/uav", BehaviorState.TAKE_OFF, climb, MultiDOFJointTrajectory,
               lambda g: len(g["reference"]) >= 2, position=climb[0])
    first = got["reference"][0].points[0].transforms[0].translation
    assert (first.x, first.y) == pytest.approx((1.0, 2.0)) and first.z == pytest.approx(0.05, abs=1e-3)
    rising = [p.velocities[0].linear.z for msg in got["reference"] for p in msg.points]
    assert max(rising) > 0.1 and min(rising) >= -1e-9  # straight up, never down

    rclpy_context = rclpy.context.Context()
    got = _run(rclpy_context, "/team_1/uav", BehaviorState.UAV_LOOK_AROUND, [], MultiDOFJointTrajectory,
               lambda g: len(g["reference"]) >= 3)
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
        planner.plan = turn_in_place([1.0, 1.0, 5.0], 0.0, 2.0 * np.pi)  # just turned round: reference yaw 2 pi
        segment = cv.make_path(0.0, [[1.0, 1.0, 5.0], [6.0, 1.0, 5.0]])
        planner._on_behavior(BehaviorState(behavior=BehaviorState.FLYING, name="FLYING", supported=True, segment=segment))
        assert planner.plan.yaw[0] == pytest.approx(2.0 * np.pi)  # not 0: no 2 pi step for the yaw integral
        planner.destroy_node()
    finally:
        rclpy.shutdown(context=ros_context)


def test_biped_turning_in_place_gets_a_stepping_reference(ros_context):
    from urts_interfaces.msg import BehaviorState

    msg_points = []  # TURNING carries no path, only the heading to turn to
    got = _run(ros_context, "/team_1/biped_2", BehaviorState.TURNING, msg_points, JointTrajectory,
               lambda g: len(g["reference"]) >= 2 and g["footsteps"], position=(1.0, 1.0, 0.3), target_yaw=np.pi / 2)
    footsteps = got["footsteps"][-1]
    feet = cv.path_to_array(footsteps)
    assert len(feet) >= 6 and np.abs(feet[:, :2] - [1.0, 1.0]).max() < 0.2  # stepping on the spot
    last_yaw = euler_from_quaternion(cv.quaternion_to_array(footsteps.poses[-1].pose.orientation))[2]
    assert last_yaw == pytest.approx(np.pi / 2, abs=0.05)  # and ending turned to the target heading


@contextmanager
def _planner_walking(context, path):
    """A biped motion_planner (not spun) that has planned a walk along ``path`` from standing at t = 0."""
    from urts_interfaces.msg import BehaviorState
    from urts_motion.node import MotionPlanner

    rclpy.init(context=context)
    try:
        planner = MotionPlanner(context=context, namespace="/team_1/biped_2")
        planner.odom = cv.make_odometry(0.0, [0.0, 0.0, 0.3], [0.0, 0.0, 0.0, 1.0], np.zeros(3), np.zeros(3))
        walk = BehaviorState(behavior=BehaviorState.WALKING, name="WALKING", supported=True,
                             segment=cv.make_path(0.0, path))
        planner._plan_biped(walk, cv.path_to_array(walk.segment), 0.0)
        yield planner, walk
        planner.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_a_new_walk_waits_when_the_running_one_ends_before_the_splice_point(ros_context):
    from urts_motion.node import SPLICE_LEAD_S

    with _planner_walking(ros_context, [[0.0, 0.0], [0.5, 0.0]]) as (planner, walk):
        first = planner.plan
        late = first.t[-1] - 0.5 * SPLICE_LEAD_S  # still stepping, but done before a splice could take over
        planner._plan_biped(walk, cv.path_to_array(walk.segment), late)
        assert planner.plan is first and planner.deferred is walk  # planned from standing once it has ended


def test_a_turn_cuts_a_long_running_walk_short_instead_of_waiting_for_its_end(ros_context):
    from urts_interfaces.msg import BehaviorState
    from urts_motion.node import SPLICE_LEAD_S

    with _planner_walking(ros_context, [[0.0, 0.0], [6.0, 0.0]]) as (planner, _):
        first = planner.plan
        turn = BehaviorState(behavior=BehaviorState.TURNING, name="TURNING", supported=True,
                             segment=cv.make_path(0.0, []), target_yaw=np.pi / 2)
        planner._plan_biped(turn, [], 5.0)
        stopped = planner.plan
        assert planner.deferred is turn and not planner.plan_is_turn  # the turn itself starts from standing
        assert stopped.t[-1] < 5.0 + SPLICE_LEAD_S + 3.0 < first.t[-1]  # a few steps, not the rest of the 6 m
        k = stopped.index_at(5.0)
        np.testing.assert_allclose(stopped.q[:k], first.q[:k])  # spliced: what was streamed stays as it was
