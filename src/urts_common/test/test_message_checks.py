"""The strict readers of urts_common.conversions on arbitrary messages (hypothesis), and the rejection guard.

Property: whatever a message holds, a reader either returns finite arrays of the shapes it documents or raises
InvalidMessage naming the field; never another exception (that would end the node's spin: a crash).
"""

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, Quaternion, Transform, Twist, Vector3
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from trajectory_msgs.msg import (
    JointTrajectory,
    JointTrajectoryPoint,
    MultiDOFJointTrajectory,
    MultiDOFJointTrajectoryPoint,
)

from urts_common import conversions as cv
from urts_common import topics
from urts_common.rejections import InputRejections
from urts_interfaces.msg import Task

NAMES = ["a", "b", "c"]
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)
SMALL_FLOAT = st.one_of(st.floats(-10, 10), st.sampled_from([math.nan, math.inf, -math.inf]))
ROW = st.lists(SMALL_FLOAT, max_size=4)
OFFSET = st.builds(Duration, sec=st.integers(0, 3), nanosec=st.integers(0, 999_999_999))
SETTINGS = settings(max_examples=300, deadline=None)


@st.composite
def joint_trajectories(draw):
    names = draw(st.lists(st.sampled_from(NAMES + ["d"]), max_size=4))
    points = draw(
        st.lists(
            st.builds(JointTrajectoryPoint, positions=ROW, velocities=ROW, accelerations=ROW, time_from_start=OFFSET),
            max_size=4,
        )
    )
    return JointTrajectory(joint_names=names, points=points)


@SETTINGS
@given(msg=joint_trajectories())
def test_a_joint_trajectory_reads_as_finite_arrays_in_the_asked_order_or_is_invalid(msg):
    try:
        times, q, qd, qdd = cv.joint_trajectory_to_arrays(msg, NAMES)
    except cv.InvalidMessage as exc:
        assert str(exc)
        return
    assert len(times) >= 1 and np.all(np.diff(times) > 0)
    for values in (q, qd, qdd):
        assert values.shape == (len(times), len(NAMES)) and np.isfinite(values).all()
    order = [list(msg.joint_names).index(n) for n in NAMES]
    np.testing.assert_array_equal(q[0], np.asarray(msg.points[0].positions)[order])


VECTOR = st.builds(Vector3, x=SMALL_FLOAT, y=SMALL_FLOAT, z=SMALL_FLOAT)
QUATERNION = st.builds(Quaternion, x=SMALL_FLOAT, y=SMALL_FLOAT, z=SMALL_FLOAT, w=SMALL_FLOAT)


@st.composite
def uav_trajectories(draw):
    twist = st.builds(Twist, linear=VECTOR, angular=VECTOR)
    point = st.builds(
        MultiDOFJointTrajectoryPoint,
        transforms=st.lists(st.builds(Transform, translation=VECTOR, rotation=QUATERNION), max_size=2),
        velocities=st.lists(twist, max_size=1),
        accelerations=st.lists(twist, max_size=1),
        time_from_start=OFFSET,
    )
    return MultiDOFJointTrajectory(joint_names=["base_link"], points=draw(st.lists(point, max_size=3)))


@SETTINGS
@given(msg=uav_trajectories())
def test_a_uav_trajectory_reads_as_finite_arrays_or_is_invalid(msg):
    try:
        times, position, yaw, velocity, yaw_rate, acceleration, yaw_acc = cv.uav_trajectory_to_arrays(msg)
    except cv.InvalidMessage as exc:
        assert str(exc)
        return
    assert len(times) >= 1 and np.all(np.diff(times) > 0)
    for values in (position, yaw, velocity, yaw_rate, acceleration, yaw_acc):
        assert len(values) == len(times) and np.isfinite(values).all()


@SETTINGS
@given(names=st.lists(st.sampled_from(NAMES + ["d"]), max_size=4), effort=ROW)
def test_a_command_reads_in_the_asked_order_or_is_invalid(names, effort):
    msg = cv.make_command(0.0, names)
    msg.effort = effort
    try:
        values = cv.command_to_array(msg, NAMES)
    except cv.InvalidMessage as exc:
        assert str(exc)
        return
    assert set(NAMES) <= set(names) and len(set(names)) == len(names)  # another channel is left out
    np.testing.assert_array_equal(values, [effort[names.index(n)] for n in NAMES])


@SETTINGS
@given(points=st.lists(st.tuples(SMALL_FLOAT, SMALL_FLOAT), max_size=5), repeat=st.booleans())
def test_a_route_has_points_all_finite_and_none_repeated_or_is_invalid(points, repeat):
    if repeat and points:
        points = points + [points[-1]]
    msg = cv.make_path(0.0, points, yaws=[0.0] * len(points))
    try:
        route = cv.route_to_array(msg)
    except cv.InvalidMessage as exc:
        assert str(exc)
        return
    assert len(route) >= 1 and np.isfinite(route).all()
    assert np.all(np.linalg.norm(np.diff(route, axis=0), axis=1) > 0)


@SETTINGS
@given(
    pose=st.lists(ANY_FLOAT, min_size=7, max_size=7),
    twist=st.lists(ANY_FLOAT, min_size=6, max_size=6),
)
def test_odometry_reads_as_finite_arrays_or_is_invalid(pose, twist):
    msg = Odometry()
    p, o, v = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = pose
    v.linear.x, v.linear.y, v.linear.z, v.angular.x, v.angular.y, v.angular.z = twist
    try:
        t, position, quaternion, velocity, rate = cv.odometry_to_arrays(msg)
    except cv.InvalidMessage as exc:
        assert "not finite" in str(exc) or "not a rotation" in str(exc)
        return
    assert all(math.isfinite(x) for x in pose + twist)
    for values in (position, quaternion, velocity, rate):
        assert np.isfinite(values).all()


@SETTINGS
@given(
    task_id=st.sampled_from(["", "t1"]),
    kind=st.integers(0, 255),
    state=st.integers(0, 255),
    goal=st.tuples(SMALL_FLOAT, SMALL_FLOAT, SMALL_FLOAT),
    waypoints=st.lists(st.tuples(SMALL_FLOAT, SMALL_FLOAT), max_size=3),
    priority=SMALL_FLOAT,
)
def test_a_task_is_valid_exactly_when_an_agent_can_act_on_it(task_id, kind, state, goal, waypoints, priority):
    msg = Task(
        id=task_id,
        type=kind,
        state=state,
        goal=Point(x=goal[0], y=goal[1], z=goal[2]),
        waypoints=[Point(x=x, y=y) for x, y in waypoints],
        priority=priority,
    )
    if not task_id:
        valid = state == Task.STATE_DONE
    else:
        finite = all(math.isfinite(v) for v in (*goal, *(c for w in waypoints for c in w), priority))
        valid = kind <= Task.TYPE_GET_SUPPLIES and state <= Task.STATE_PREEMPTED and finite
        valid = valid and (kind != Task.TYPE_SEARCH or bool(waypoints))
    try:
        cv.check_task(msg)
    except cv.InvalidMessage as exc:
        assert not valid, exc
        return
    assert valid


def test_a_new_task_may_come_without_an_id():
    cv.check_task(Task(type=Task.TYPE_RESCUE), new=True)
    with pytest.raises(cv.InvalidMessage, match="only the idle message"):
        cv.check_task(Task(type=Task.TYPE_RESCUE))


class StubNode:
    """As much of rclpy's Node as InputRejections uses, recording what it publishes and logs."""

    def __init__(self):
        self.published, self.warnings = [], []
        node = self

        class Publisher:
            def publish(self, msg):
                node.published.append(msg)

        class Logger:
            def warning(self, text):
                node.warnings.append(text)

        class Clock:
            def now(self):
                class Now:
                    def to_msg(self):
                        return cv.to_time(1.5)

                return Now()

        self._publisher, self._logger, self._clock = Publisher(), Logger(), Clock()

    def create_timer(self, period, callback):
        self.timer = callback

    def create_publisher(self, msg_type, topic, qos):
        assert topic == topics.DIAGNOSTICS
        return self._publisher

    def get_logger(self):
        return self._logger

    def get_clock(self):
        return self._clock

    def get_fully_qualified_name(self):
        return "/team_1/uav/controller"

    def get_namespace(self):
        return "/team_1/uav"

    def resolve_topic_name(self, topic):
        return topic if topic.startswith("/") else f"{self.get_namespace()}/{topic}"


def test_a_guarded_callback_keeps_its_arity_and_reports_each_rejection():
    node = StubNode()
    rejections = InputRejections(node)
    taken = []

    def take(msg):
        if msg is None:
            raise cv.InvalidMessage("msg is None")
        taken.append(msg)

    one = rejections.guard("reference", take)
    two = rejections.guard("measurement", lambda msg, info: take(msg))
    one(1)
    one(None)
    two(None, "info")
    two(None, "info")
    assert taken == [1]
    assert rejections.counts == {"/team_1/uav/reference": 1, "/team_1/uav/measurement": 2}
    last = node.published[-1].status[0]
    assert last.name == f"/team_1/uav/controller: {topics.REJECTED_INPUT_STATUS}" and "msg is None" in last.message
    assert {kv.key: kv.value for kv in last.values} == {
        f"{topics.REJECTED_COUNT_KEY}/team_1/uav/measurement": "2",
        f"{topics.REJECTED_COUNT_KEY}/team_1/uav/reference": "1",
    }
    assert len(node.published) == 3
    node.timer()  # the status again, for a reader that matched late
    assert len(node.published) == 4 and node.published[-1].status[0].values == last.values
    assert len(node.warnings) == 2  # once per topic within LOG_PERIOD_S; the count is in every status
    with pytest.raises(ZeroDivisionError):  # anything but InvalidMessage is the node's own bug: not swallowed
        rejections.guard("reference", lambda msg: 1 / 0)(1)
