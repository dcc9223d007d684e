"""The launcher on the default scenario: the topic graph over real DDS, and clean interruption. (--duration, its
exit 3, summary, report and recording: tests/test_attack.py.)"""

import signal
import subprocess
import time

import pytest
from support import (
    DEFAULT_SCENARIO,
    RosProbe,
    assert_stopped_in_time,
    child_pids,
    launcher_cmd,
    pid_alive,
    signal_and_wait,
)

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)


def start_launcher(env, *args):
    return subprocess.Popen(
        launcher_cmd(DEFAULT_SCENARIO, *args), env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


AGENTS = ["/team_1/uav", "/team_1/biped_2", "/team_1/biped_3"]


def expected_graph():
    graph = {
        "/clock": "rosgraph_msgs/msg/Clock",
        "/map": "nav_msgs/msg/OccupancyGrid",
        "/detections": "urts_interfaces/msg/TargetDetectionArray",
    }
    for ns in AGENTS:
        graph[f"{ns}/odom"] = "nav_msgs/msg/Odometry"
        graph[f"{ns}/measurement"] = "nav_msgs/msg/Odometry" if ns.endswith("uav") else "sensor_msgs/msg/JointState"
    return graph


def test_topic_graph_map_latched_and_sigint_stops_everything(ros_env, domain_id):
    from nav_msgs.msg import OccupancyGrid
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    launcher = start_launcher(ros_env, "--duration", "600")
    try:
        with RosProbe(domain_id) as probe:
            expected = expected_graph()
            graph = probe.wait_for_topics(expected, timeout=90)
            for name, type_name in expected.items():
                assert type_name in graph.get(name, []), f"{name} ({type_name}) missing; graph: {sorted(graph)}"
            pubs = probe.node.get_publishers_info_by_topic("/map")
            assert pubs and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
            # A subscriber that joins late still gets the map: it is latched.
            probe.spin(1.0)
            latched = QoSProfile(
                depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
            )
            grid = probe.wait_for_message(OccupancyGrid, "/map", latched, timeout=10)
            assert grid is not None and grid.info.width == 200 and grid.info.height == 200
            assert any(v == 100 for v in grid.data), "obstacles are not on the map"
            check_viewer_topics(probe, latched)
    finally:
        out, stopped_in = signal_and_wait(launcher, timeout=30)
    assert launcher.returncode == 128 + signal.SIGINT, out
    assert_stopped_in_time(out, stopped_in)
    pids = child_pids(out)
    assert pids, out
    assert not [p for p in pids if pid_alive(p)], "orphan child processes"


def check_viewer_topics(probe, latched):
    """What RViz or Foxglove need (issue 11, item 5), over DDS: each agent's URDF (latched), /tf_static
    (map -> <ns>/odom; <ns>/base_link -> a biped's root link), /tf (<ns>/odom -> <ns>/base_link, every biped
    link), /markers (agents and team areas at least) and the area seen (/coverage, latched, the map's
    geometry)."""
    from nav_msgs.msg import OccupancyGrid
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage
    from visualization_msgs.msg import MarkerArray

    from urts_common.coverage_grid import NOT_FREE, SEEN, UNSEEN

    for ns in AGENTS:
        urdf = probe.wait_for_message(String, f"{ns}/robot_description", latched, timeout=10)
        assert urdf is not None and "<robot name=" in urdf.data, ns
    static = probe.wait_for_message(TFMessage, "/tf_static", latched, timeout=10)
    edges = {(t.header.frame_id, t.child_frame_id) for t in static.transforms}
    assert {("map", f"{ns[1:]}/odom") for ns in AGENTS} <= edges
    assert ("team_1/biped_2/base_link", "team_1/biped_2/pelvis") in edges
    tf = probe.wait_for_message(
        TFMessage, "/tf", QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE), timeout=10
    )
    edges = {(t.header.frame_id, t.child_frame_id) for t in tf.transforms}
    assert {(f"{ns[1:]}/odom", f"{ns[1:]}/base_link") for ns in AGENTS} <= edges
    assert ("team_1/biped_3/pelvis", "team_1/biped_3/r_foot") in edges and len(edges) == 3 + 2 * 13
    markers = probe.wait_for_message(MarkerArray, "/markers", latched, timeout=10)
    namespaces = {m.ns for m in markers.markers}
    assert {"agents", "team_areas"} <= namespaces, namespaces
    coverage = probe.wait_for_message(OccupancyGrid, "/coverage", latched, timeout=10)
    assert coverage is not None and (coverage.info.width, coverage.info.height) == (200, 200)
    assert set(coverage.data) <= {SEEN, UNSEEN, NOT_FREE} and SEEN in coverage.data


def test_a_child_dying_under_the_shutdown_policy_stops_the_rest_and_names_it(ros_env):
    import os
    import re

    launcher = start_launcher(ros_env, "--duration", "600")
    lines = []
    victim = None
    try:
        deadline = time.monotonic() + 60
        while victim is None and time.monotonic() < deadline:
            line = launcher.stdout.readline()
            lines.append(line)
            if "started /team_1/biped_3 (pid" in line:  # the agent's process (--compose agent, the default)
                victim = int(re.search(r"\(pid (\d+)\)", line).group(1))
        assert victim is not None, "".join(lines)
        os.kill(victim, signal.SIGKILL)
        rest, _ = launcher.communicate(timeout=30)
    finally:
        if launcher.poll() is None:
            launcher.kill()
            launcher.wait()
    out = "".join(lines) + rest
    assert launcher.returncode == 1, out
    assert re.search(
        r"/team_1/biped_3 \(pid \d+\) killed by SIGKILL at [\d.]+ sim s: stopping the run "
        r"\(policy shutdown\)",
        out,
    ), out
    assert not [p for p in child_pids(out) if pid_alive(p)], "orphan child processes"
