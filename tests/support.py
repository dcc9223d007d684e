"""Helpers for the system tests (importable: pytest.ini puts tests/ on the path)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENARIO = ROOT / "src" / "urts_bringup" / "scenarios" / "default.yaml"
#: 8 m x 8 m, two victims: completes in about 45 sim s
SHORT_SCENARIO = DEFAULT_SCENARIO.parent / "short.yaml"


def free_domain_id(attempt: int = 0) -> int:
    """The ROS_DOMAIN_ID for one DDS test: 10..99, spread by process, time and ``attempt``.

    Every DDS test of the project takes its domain here. Ids above 101 put Fast DDS's ports in Linux's
    ephemeral range; spreading keeps two test runs on one machine (two sessions, CI and a developer)
    apart in most cases, and tests that must be alone also check that the domain is quiet.
    """
    spread = os.getpid() * 11 + int(time.monotonic() * 1000) + 7 * attempt
    return 10 + spread % 90


def node_env(domain_id: int) -> dict:
    """The environment of a node process on ``domain_id``, DDS on loopback."""
    return dict(
        os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1"
    )


def start_node(module: str, name: str, domain_id: int, namespace: str = "", params: dict = None) -> subprocess.Popen:
    """``module``'s main() as a node process on sim time, output captured (read it with stop_node)."""
    args = ["--ros-args", "-r", f"__node:={name}", "-p", "use_sim_time:=true"]
    if namespace:
        args += ["-r", f"__ns:={namespace}"]
    for key, value in (params or {}).items():
        text = (
            ("true" if value else "false")
            if isinstance(value, bool)
            else ("[" + ",".join(f"'{v}'" for v in value) + "]" if isinstance(value, list) else str(value))
        )
        args += ["-p", f"{key}:={text}"]
    code = f"import sys; from {module} import main; sys.exit(main())"
    return subprocess.Popen(
        [sys.executable, "-c", code, *args],
        env=node_env(domain_id),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def stop_node(proc: subprocess.Popen) -> str:
    """SIGINT, then SIGKILL after 5 s; returns what the node printed."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.stdout.read() if proc.stdout else ""


def launcher_cmd(*args):
    return [sys.executable, "-m", "urts_bringup.launcher", *map(str, args)]


def run_launcher(*args, env=None, timeout=60):
    return subprocess.run(launcher_cmd(*args), env=env, capture_output=True, text=True, timeout=timeout)


class RosProbe:
    """An rclpy node in its own context on a given domain, for looking at a running graph."""

    def __init__(self, domain_id: int, name: str = "urts_test_probe"):
        import rclpy

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        from rclpy.executors import SingleThreadedExecutor

        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin(self, seconds: float) -> None:
        import time

        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def topic_types(self) -> dict:
        return {name: types for name, types in self.node.get_topic_names_and_types()}

    def wait_for_topics(self, expected: dict, timeout: float) -> dict:
        """Spin until every ``name: type`` in ``expected`` is in the graph with a publisher seen; return the graph.

        A name alone is not enough: the run's recorder subscribes to every topic, and the probe may discover
        that subscription before the publisher (a fresh clone's run saw /map without its publisher)."""
        import time

        end = time.monotonic() + timeout
        graph = {}
        while time.monotonic() < end:
            graph = self.topic_types()
            if all(t in graph.get(n, []) and self.node.get_publishers_info_by_topic(n) for n, t in expected.items()):
                break
            self.spin(0.2)
        return graph

    def wait_for_message(self, msg_type, topic: str, qos, timeout: float):
        got = []
        sub = self.node.create_subscription(msg_type, topic, got.append, qos)
        import time

        end = time.monotonic() + timeout
        while not got and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
        self.node.destroy_subscription(sub)
        return got[0] if got else None

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def child_pids(launcher_output: str) -> list:
    """The pids the launcher reported as started ("started <label> (pid N)")."""
    import re

    return [int(p) for p in re.findall(r"started \S+ \(pid (\d+)\)", launcher_output)]


def pid_alive(pid: int) -> bool:
    import os

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def check_recording_readable(path, label, expect_messages: bool):
    """The recording of an interrupted run opens in the rosbags reader and every message in it decodes; it holds
    messages once the sim has run (a stop before its first period may leave it empty)."""
    from rosbags.highlevel import AnyReader

    assert path.exists(), f"{label}: no run.mcap"
    count = 0
    with AnyReader([path]) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            count += 1
    assert count > 0 or not expect_messages, f"{label}: run.mcap holds no message"
