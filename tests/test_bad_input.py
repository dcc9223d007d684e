"""Issue 13, item 6: bad input on topics, sent over DDS to every node type of a running mission.

The short mission runs (launcher, every node in its own process group, real DDS); a probe on the mission's domain
sends messages that hypothesis draws, each with at least one defect by construction: a value that is not finite, a
joint or channel missing, renamed or repeated, rows of the wrong length, times that do not increase, a path that is
empty or repeats a pose, a task of no type or with an empty id, a status from an agent the mission does not have.

- Topics (the sim's command, a controller's reference, a motion planner's decision, a behaviour node's task and
  plan, the ground station's status input): each message is rejected, which the node reports on /diagnostics
  (``<node>: rejected input``, a count per topic) within a few seconds, logging why.
- The path planner's action and the ground station's service answer a bad goal or request with their error code
  and a message that names the cause (``not finite``, ``outside the map``, ``unknown``).
- Afterwards the agents go on as before (the UAV in the air, no fall, no lockstep miss, no node crashed), the run
  stops cleanly on SIGINT (no traceback, no orphan), and its summary counts the rejections. (The short mission's
  completion is tests/test_mission_end_to_end.py's: waiting for it here would add a minute.)
"""

import json
import math
import signal
import subprocess
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from support import SHORT_SCENARIO, child_pids, launcher_cmd, pid_alive

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Point, Quaternion  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from support import RosProbe  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory  # noqa: E402

from urts_common import conversions as cv  # noqa: E402
from urts_common import topics  # noqa: E402
from urts_common.robots import BIPED_JOINT_NAMES, UAV_COMMAND_NAMES  # noqa: E402
from urts_interfaces.action import ComputePathToPose  # noqa: E402
from urts_interfaces.msg import ActuatorCommand, AgentStatus, BehaviorState, Task  # noqa: E402
from urts_interfaces.srv import ManageTask  # noqa: E402

UAV, BIPED = "/team_1/uav", "/team_1/biped_2"
#: examples per kind of message; each waits for its rejection, so the barrage takes about a minute
EXAMPLES = 8
#: wall seconds for a node to report one rejection (the mission runs beside it on two cores)
REJECTION_TIMEOUT_S = 15.0
EXAMPLE_SETTINGS = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,  # the same messages on every machine: a failure names one that can be sent again
    database=None,
    phases=[Phase.explicit, Phase.generate],  # no shrinking: each try costs a round trip through a mission
    suppress_health_check=list(HealthCheck),
)
NOT_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])
NAME = st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12)


# ---------------------------------------------------------------- strategies: one defect each, by construction


@st.composite
def bad_joint_references(draw):
    k = draw(st.integers(1, 4))
    names = list(BIPED_JOINT_NAMES)
    q = np.zeros((k, 12))
    msg = cv.make_joint_trajectory(100.0, names, 100.0 + 0.01 * np.arange(k), q, q, q)
    defect = draw(st.sampled_from(["not finite", "missing", "renamed", "repeated", "ragged", "no points", "times"]))
    if defect == "not finite":
        field = draw(st.sampled_from(["positions", "velocities", "accelerations"]))
        row = getattr(msg.points[draw(st.integers(0, k - 1))], field)
        row[draw(st.integers(0, 11))] = draw(NOT_FINITE)
    elif defect in ("missing", "ragged"):
        j = draw(st.integers(0, 11))
        if defect == "missing":
            msg.joint_names = names[:j] + names[j + 1 :]
            for point in msg.points:
                point.positions = [v for i, v in enumerate(point.positions) if i != j]
                point.velocities = point.accelerations = []
        else:
            msg.points[draw(st.integers(0, k - 1))].positions = [0.0] * j
    elif defect == "renamed":
        msg.joint_names[draw(st.integers(0, 11))] = draw(NAME.filter(lambda n: n not in BIPED_JOINT_NAMES))
    elif defect == "repeated":
        i, j = draw(st.lists(st.integers(0, 11), min_size=2, max_size=2, unique=True))
        msg.joint_names[i] = names[j]
    elif defect == "no points":
        msg.points = []
    else:
        msg.points.append(msg.points[-1])
    return msg


@st.composite
def bad_uav_references(draw):
    k = draw(st.integers(1, 4))
    zeros = np.zeros((k, 3))
    msg = cv.make_uav_trajectory(
        100.0, 100.0 + 0.01 * np.arange(k), zeros, np.zeros(k), zeros, np.zeros(k), zeros, np.zeros(k)
    )
    point = msg.points[draw(st.integers(0, k - 1))]
    defect = draw(st.sampled_from(["translation", "velocity", "acceleration", "rotation", "transforms", "no points"]))
    if defect == "translation":
        setattr(point.transforms[0].translation, draw(st.sampled_from("xyz")), draw(NOT_FINITE))
    elif defect == "velocity":
        setattr(point.velocities[0].linear, draw(st.sampled_from("xyz")), draw(NOT_FINITE))
    elif defect == "acceleration":
        point.accelerations[0].angular.z = draw(NOT_FINITE)
    elif defect == "rotation":
        point.transforms[0].rotation = Quaternion(x=0.0, y=0.0, z=0.0, w=draw(st.sampled_from([0.0, math.nan])))
    elif defect == "transforms":
        point.transforms = []
    else:
        msg.points = []
    return msg


@st.composite
def bad_uav_commands(draw):
    names = list(UAV_COMMAND_NAMES)
    effort = [20.0, 0.0, 0.0, 0.0]
    defect = draw(st.sampled_from(["not finite", "missing", "renamed", "count"]))
    if defect == "not finite":
        effort[draw(st.integers(0, 3))] = draw(NOT_FINITE)
    elif defect == "missing":
        j = draw(st.integers(0, 3))
        names, effort = names[:j] + names[j + 1 :], effort[:j] + effort[j + 1 :]
    elif defect == "renamed":
        names[draw(st.integers(0, 3))] = draw(NAME.filter(lambda n: n not in UAV_COMMAND_NAMES))
    else:
        effort = effort[: draw(st.integers(0, 3))]
    msg = cv.make_command(0.0, names)  # stamped t = 0: never an answer the lockstep takes instead of the controller's
    msg.effort = effort
    return msg


@st.composite
def bad_decisions(draw):
    """A biped decision: a walk whose segment cannot be walked, or a turn to a yaw that is not finite."""
    points = [[3.0, 1.5], [3.5, 1.6], [4.0, 1.7]]
    defect = draw(st.sampled_from(["empty walk", "repeated pose", "not finite point", "yaw"]))
    behavior = BehaviorState.TURNING if defect == "yaw" and draw(st.booleans()) else BehaviorState.WALKING
    if defect == "repeated pose":
        i = draw(st.integers(0, 2))
        points.insert(i, points[i])
    elif defect == "not finite point":
        points[draw(st.integers(0, 2))][draw(st.integers(0, 1))] = draw(NOT_FINITE)
    segment = cv.make_path(0.0, points if defect != "empty walk" else [], yaws=[0.0] * len(points))
    name = "WALKING" if behavior == BehaviorState.WALKING else "TURNING"
    return BehaviorState(
        header=cv.make_header(0.0),
        behavior=behavior,
        name=name,
        category=BehaviorState.CATEGORY_MOVING,
        supported=True,
        segment=segment if defect != "empty walk" else Path(header=cv.make_header(0.0)),
        target_yaw=draw(NOT_FINITE) if defect == "yaw" else 0.0,
    )


@st.composite
def bad_tasks(draw):
    task = Task(id="probe_task", type=Task.TYPE_RESCUE, state=Task.STATE_ACTIVE, agent=BIPED, goal=Point(x=5.5, y=2.5))
    defect = draw(st.sampled_from(["goal", "waypoint", "priority", "type", "state", "empty id", "search"]))
    if defect == "goal":
        setattr(task.goal, draw(st.sampled_from("xyz")), draw(NOT_FINITE))
    elif defect == "waypoint":
        task.waypoints = [Point(x=1.0, y=1.0), Point(x=draw(NOT_FINITE), y=2.0)]
    elif defect == "priority":
        task.priority = draw(NOT_FINITE)
    elif defect == "type":
        task.type = draw(st.integers(4, 255))
    elif defect == "state":
        task.state = draw(st.integers(7, 255))
    elif defect == "empty id":
        task.id, task.state = "", draw(st.sampled_from([Task.STATE_PENDING, Task.STATE_ACTIVE, Task.STATE_ASSIGNED]))
    else:
        task.type = Task.TYPE_SEARCH
    return task


@st.composite
def bad_plans(draw):
    points = [[3.0, 1.5], [4.0, 2.0], [5.5, 2.5]]
    defect = draw(st.sampled_from(["repeated pose", "not finite", "frame"]))
    if defect == "repeated pose":
        i = draw(st.integers(0, 2))
        points.insert(i, points[i])
    elif defect == "not finite":
        points[draw(st.integers(0, 2))][draw(st.integers(0, 1))] = draw(NOT_FINITE)
    frame = draw(NAME.filter(lambda n: n != topics.MAP_FRAME)) if defect == "frame" else topics.MAP_FRAME
    return cv.make_path(0.0, points, yaws=[0.0] * len(points), frame_id=frame)


@st.composite
def bad_statuses(draw):
    msg = AgentStatus(agent=BIPED, agent_type=AgentStatus.TYPE_BIPED, health=AgentStatus.HEALTH_OK)
    msg.pose.orientation.w = 1.0
    defect = draw(st.sampled_from(["unknown agent", "health", "position", "progress"]))
    if defect == "unknown agent":
        msg.agent = "/team_9/" + draw(NAME)
    elif defect == "health":
        msg.health = draw(st.integers(5, 255))
    elif defect == "position":
        setattr(msg.pose.position, draw(st.sampled_from("xyz")), draw(NOT_FINITE))
    else:
        msg.task_progress = draw(NOT_FINITE)
    return msg


# ---------------------------------------------------------------- the probe


class Rejections:
    """The counts of rejected messages per (node, topic) on /diagnostics (urts_common.rejections)."""

    def __init__(self, probe):
        self.counts: dict[tuple[str, str], int] = {}
        probe.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on, topics.qos_profiles()["events"])

    def _on(self, msg):
        for status in msg.status:
            node, _, what = status.name.rpartition(": ")
            if what == topics.REJECTED_INPUT_STATUS:
                for kv in status.values:
                    key = (node, kv.key.removeprefix(topics.REJECTED_COUNT_KEY))
                    self.counts[key] = max(self.counts.get(key, 0), int(kv.value))


def send_each_and_expect_rejections(probe, rejections, publisher, node, topic, strategy):
    sent = []

    @EXAMPLE_SETTINGS
    @given(msg=strategy)
    def send(msg):
        before = rejections.counts.get((node, topic), 0)
        publisher.publish(msg)
        sent.append(msg)
        assert probe.spin_until(lambda: rejections.counts.get((node, topic), 0) > before, REJECTION_TIMEOUT_S), (
            f"{node} did not report rejecting {msg} on {topic}"
        )

    send()
    return len(sent)


def subscribed(probe, topic, node, publisher) -> bool:
    """Whether ``node`` (its full name) reads ``topic`` and ``publisher`` has matched every reader seen."""
    readers = probe.node.get_subscriptions_info_by_topic(topic)
    names = {f"{r.node_namespace.rstrip('/')}/{r.node_name}" for r in readers}
    return node in names and publisher.get_subscription_count() >= len(readers)


def call(probe, future, timeout=REJECTION_TIMEOUT_S):
    assert probe.spin_until(future.done, timeout), "no answer"
    return future.result()


def test_bad_messages_to_every_node_type_are_rejected_and_the_agents_go_on(ros_env, domain_id, tmp_path):
    out_dir = tmp_path / "run"
    launcher = subprocess.Popen(
        launcher_cmd(SHORT_SCENARIO, "--out", out_dir, "--no-record"),
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    probe = RosProbe(domain_id, "urts_bad_input_probe")
    sent = {}
    try:
        qos = topics.qos_profiles()
        rejections = Rejections(probe)
        targets = [
            # (node that rejects, topic, type, publisher QoS, strategy)
            ("/sim_bridge", f"{UAV}/{topics.COMMAND}", ActuatorCommand, "lockstep", bad_uav_commands()),
            (
                f"{UAV}/controller",
                f"{UAV}/{topics.REFERENCE}",
                MultiDOFJointTrajectory,
                "lockstep",
                bad_uav_references(),
            ),
            (f"{BIPED}/controller", f"{BIPED}/{topics.REFERENCE}", JointTrajectory, "lockstep", bad_joint_references()),
            (f"{BIPED}/motion_planner", f"{BIPED}/{topics.BEHAVIOR}", BehaviorState, "latched", bad_decisions()),
            (f"{BIPED}/behavior", f"{BIPED}/{topics.TASK}", Task, "latched", bad_tasks()),
            (f"{BIPED}/behavior", f"{BIPED}/{topics.PLAN}", Path, "latched", bad_plans()),
            ("/task_allocator", topics.AGENT_STATUS_ALL, AgentStatus, "events", bad_statuses()),
        ]
        # the mission under way: sim time running and the biped's path planner with a map (its first plan is out)
        clock, plans = [], []
        probe.node.create_subscription(Clock, topics.CLOCK, lambda m: clock.append(cv.seconds(m.clock)), 10)
        probe.node.create_subscription(Path, f"{BIPED}/{topics.PLAN}", plans.append, qos["latched"])
        assert probe.spin_until(lambda: plans and clock and clock[-1] > 1.0, 120), "the mission never got going"
        for node, topic, msg_type, profile, strategy in targets:
            publisher = probe.node.create_publisher(msg_type, topic, qos[profile])
            # the node itself, not only another reader of the topic (a controller subscribes once its gains are in)
            assert probe.spin_until(lambda: subscribed(probe, topic, node, publisher), 120), (
                f"{node} never subscribed to {topic}"
            )
            sent[(node, topic)] = send_each_and_expect_rejections(probe, rejections, publisher, node, topic, strategy)

        # the path planner's action: error codes and their causes
        planner = ActionClient(probe.node, ComputePathToPose, f"{BIPED}/{topics.COMPUTE_PATH}")
        assert planner.wait_for_server(timeout_sec=30.0)
        codes = ComputePathToPose.Result
        for x, y, code, cause in (
            (math.nan, 2.0, codes.GOAL_OUTSIDE_MAP, "not finite"),
            (3.0, math.inf, codes.GOAL_OUTSIDE_MAP, "not finite"),
            (30.0, 2.0, codes.GOAL_OUTSIDE_MAP, "outside the map"),
        ):
            goal = ComputePathToPose.Goal(goal=cv.make_pose_stamped(0.0, (x, y, 0.0)))
            handle = call(probe, planner.send_goal_async(goal))
            result = call(probe, handle.get_result_async()).result
            assert result.error_code == code and cause in result.error_msg, (x, y, result)

        # the ground station's service: refusals that say why
        manage = probe.node.create_client(ManageTask, topics.MANAGE_TASK)
        assert manage.wait_for_service(timeout_sec=30.0)
        request = ManageTask.Request
        for operation, task, cause in (
            (request.ADD, Task(type=Task.TYPE_RESCUE, goal=Point(x=math.nan)), "not finite"),
            (request.ADD, Task(type=9), "not a task type"),
            (request.ADD, Task(type=Task.TYPE_SEARCH), "has none"),
            (request.PIN, Task(id="rescue_1", agent="/team_9/uav"), "no agent"),
            (request.CANCEL, Task(id="no_such_task"), "no task"),
            (7, Task(id="rescue_1"), "unknown operation"),
        ):
            answer = call(probe, manage.call_async(ManageTask.Request(operation=operation, task=task)))
            assert not answer.success and cause in answer.message, (operation, task, answer)

        # the agents went on as before: the UAV takes off (or is in the air), no node of the run ended
        heights = []
        probe.node.create_subscription(
            Odometry, f"{UAV}/{topics.ODOM_THROTTLED}", lambda m: heights.append(m.pose.pose.position.z), qos["sensor"]
        )
        assert probe.spin_until(lambda: heights and heights[-1] > 2.0, 90), heights[-5:]
        assert launcher.poll() is None, "the mission ended before the barrage did: fewer examples, or a longer mission"
        time.sleep(2.0)  # the rejection statuses again (every second) for the launcher's summary
    except BaseException:
        launcher.send_signal(signal.SIGINT)
        print(launcher.communicate(timeout=60)[0][-6000:])
        raise
    finally:
        probe.close()
    launcher.send_signal(signal.SIGINT)
    out, _ = launcher.communicate(timeout=60)
    (tmp_path / "launcher.log").write_text(out)
    print(f"\nrejected by kind: {sent}")
    assert launcher.returncode == 128 + signal.SIGINT, out[-6000:]
    assert "Traceback" not in out, out[out.index("Traceback") - 2000 :][:6000]
    assert not [p for p in child_pids(out) if pid_alive(p)], "orphan child processes"
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["falls"] == 0 and summary["lockstep_misses"] == 0 and not summary["crashes"], summary
    for (node, topic), n in sent.items():
        assert summary["rejected_inputs"].get(node, {}).get(topic, 0) >= n, (node, topic, summary["rejected_inputs"])
