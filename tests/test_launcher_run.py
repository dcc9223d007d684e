"""The launcher on the default scenario: the topic graph over real DDS, --duration, and clean interruption."""
import signal
import subprocess
import time


from support import DEFAULT_SCENARIO, RosProbe, child_pids, launcher_cmd, pid_alive


def start_launcher(env, *args):
    return subprocess.Popen(launcher_cmd(DEFAULT_SCENARIO, *args), env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


AGENTS = ["/team_1/uav", "/team_1/biped_2", "/team_1/biped_3"]


def expected_graph():
    graph = {"/clock": "rosgraph_msgs/msg/Clock", "/map": "nav_msgs/msg/OccupancyGrid",
             "/detections": "urts_interfaces/msg/TargetDetectionArray"}
    for ns in AGENTS:
        graph[f"{ns}/odom"] = "nav_msgs/msg/Odometry"
        graph[f"{ns}/measurement"] = ("nav_msgs/msg/Odometry" if ns.endswith("uav") else "sensor_msgs/msg/JointState")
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
            latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            grid = probe.wait_for_message(OccupancyGrid, "/map", latched, timeout=10)
            assert grid is not None and grid.info.width == 200 and grid.info.height == 200
            assert any(v == 100 for v in grid.data), "obstacles are not on the map"
    finally:
        t0 = time.monotonic()
        launcher.send_signal(signal.SIGINT)
        out, _ = launcher.communicate(timeout=30)
        stopped_in = time.monotonic() - t0
    assert launcher.returncode == 128 + signal.SIGINT, out
    assert stopped_in < 5.0, f"stop took {stopped_in:.1f} s"
    pids = child_pids(out)
    assert pids, out
    assert not [p for p in pids if pid_alive(p)], "orphan child processes"


def test_duration_ends_run_with_exit_0_summary_and_report(ros_env, tmp_path):
    import json

    result = subprocess.run(launcher_cmd(DEFAULT_SCENARIO, "--duration", "10", "--out", str(tmp_path)), env=ros_env,
                            capture_output=True, text=True, timeout=240)
    out = result.stdout + result.stderr
    assert result.returncode == 0, out
    assert "reached 10 sim s" in out and "summary:" in out
    assert not [p for p in child_pids(out) if pid_alive(p)]
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["exit_code"] == 0 and report["sim_time_s"] >= 10.0
    assert sorted(report["agents"]) == sorted(AGENTS)
    for ns, agent in report["agents"].items():  # odometry recorded all along, a behaviour for every agent
        assert agent["final_position"] is not None and agent["behaviors"], (ns, agent)
    assert (tmp_path / "mission.png").stat().st_size > 10_000


def test_a_required_child_dying_stops_the_rest_and_names_it(ros_env):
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
            if "/team_1/biped_3/behavior (pid" in line:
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
    assert "required node /team_1/biped_3/behavior killed by SIGKILL" in out, out
    assert not [p for p in child_pids(out) if pid_alive(p)], "orphan child processes"
