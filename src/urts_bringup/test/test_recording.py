"""urts_bringup.recording: schemas that an independent ROS 2 MCAP decoder (mcap_ros2) reads back."""

import io

import pytest

rclpy = pytest.importorskip("rclpy")
from mcap_ros2.reader import read_ros2_messages  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from urts_bringup.recording import McapRecording, field_types, message_definition  # noqa: E402
from urts_interfaces.msg import BehaviorState  # noqa: E402


def test_field_types_skip_constants_primitives_and_bounds_and_qualify_short_names():
    text = (
        "uint8 IDLE=0  # a constant\nstring<=8 name\nfloat64[36] covariance\nHeader header\n"
        "geometry_msgs/Pose[] poses\nint32[<=3] counts\n"
    )
    assert field_types(text, "std_msgs") == ["std_msgs/msg/Header", "geometry_msgs/msg/Pose"]


def test_the_definition_holds_every_nested_type_once_after_the_top_level_text():
    text = message_definition("nav_msgs/msg/Odometry")
    names = [line[5:] for line in text.splitlines() if line.startswith("MSG: ")]
    for nested in (
        "std_msgs/msg/Header",
        "builtin_interfaces/msg/Time",
        "geometry_msgs/msg/PoseWithCovariance",
        "geometry_msgs/msg/Quaternion",
        "geometry_msgs/msg/Vector3",
    ):
        assert names.count(nested) == 1, names
    assert text.startswith("# This represents an estimate") or "child_frame_id" in text.split("=" * 80)[0]


def test_raw_messages_written_are_decoded_by_mcap_ros2_to_the_same_fields():
    stream = io.BytesIO()
    stream.close = lambda: None  # keep the buffer readable after close()
    recording = McapRecording(stream)
    recording.add_topic("/team_1/uav/odom", "nav_msgs/msg/Odometry")
    recording.add_topic("/team_1/uav/behavior", "urts_interfaces/msg/BehaviorState")
    odom = Odometry()
    odom.header.frame_id, odom.child_frame_id = "map", "team_1/uav/base_link"
    odom.header.stamp.sec, odom.pose.pose.position.x, odom.twist.covariance[5] = 12, 1.5, -2.0
    for k in range(3):
        odom.header.stamp.nanosec = k * 10_000_000
        recording.write("/team_1/uav/odom", serialize_message(odom), 1_000 + k)
    recording.write("/team_1/uav/behavior", serialize_message(BehaviorState(name="SEARCH", behavior=3)), 2_000)
    recording.close()
    stream.seek(0)
    got = [(m.channel.topic, m.ros_msg, m.log_time_ns) for m in read_ros2_messages(stream)]
    assert [t for t, _, _ in got] == ["/team_1/uav/odom"] * 3 + ["/team_1/uav/behavior"]
    first = got[0][1]
    assert first.header.frame_id == "map" and first.child_frame_id == "team_1/uav/base_link"
    assert first.header.stamp.sec == 12 and first.pose.pose.position.x == 1.5 and first.twist.covariance[5] == -2.0
    assert [m.header.stamp.nanosec for _, m, _ in got[:3]] == [0, 10_000_000, 20_000_000]
    assert got[3][1].name == "SEARCH" and got[3][1].behavior == 3
    assert recording.counts == {"/team_1/uav/odom": 3, "/team_1/uav/behavior": 1}


def test_the_launch_plan_starts_the_recorder_first_on_wall_time_and_only_when_recording():
    from support import DEFAULT_SCENARIO

    from urts_bringup.node_plan import RECORDER, plan_nodes
    from urts_common.scenario import load_scenario

    scenario = load_scenario(DEFAULT_SCENARIO)
    nodes, _ = plan_nodes(scenario, DEFAULT_SCENARIO, "/tmp/run.mcap", "/clock,/map")
    first = nodes[0]
    assert first.name == RECORDER
    assert first.params == {"output": "/tmp/run.mcap", "use_sim_time": False, "topics": "/clock,/map"}
    assert "use_sim_time:=false" in first.ros_args()
    assert RECORDER not in [n.name for n in plan_nodes(scenario, DEFAULT_SCENARIO)[0]]


def test_offered_qos_is_written_as_rosbag2_reads_it():
    import yaml
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from urts_bringup.recorder_node import offered_qos_yaml

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    (got,) = yaml.safe_load(offered_qos_yaml([latched]))
    assert got["depth"] == 1 and got["reliability"] == int(ReliabilityPolicy.RELIABLE)
    assert got["durability"] == int(DurabilityPolicy.TRANSIENT_LOCAL) and got["deadline"] == {"sec": 0, "nsec": 0}
    assert got["avoid_ros_namespace_conventions"] is False
