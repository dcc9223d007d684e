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
    """An rclpy node in its own context on a given domain, for looking at a running graph.

    ``poll_s``: the longest an idle spin waits before the probe looks at the clock (and ``spin_until`` at its
    condition) again; a subclass whose conditions are not messages (the graph's matched counts) polls more often.
    """

    poll_s = 0.05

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
            self.executor.spin_once(timeout_sec=self.poll_s)

    def spin_until(self, condition, timeout: float) -> bool:
        """Spin until ``condition()`` or ``timeout`` s; whether it holds."""
        import time

        end = time.monotonic() + timeout
        while not condition() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=self.poll_s)
        return condition()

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


class SimClockProbe(RosProbe):
    """A probe that owns /clock: ``advance`` steps sim time while spinning.

    ``real_time_factor`` caps the pace (sim s per wall s; None: as fast as the probe spins). A cap matters where
    a node under test judges silence in sim time: uncapped, a starved node process wakes to a clock far ahead of
    the messages still queued for it."""

    def __init__(self, domain_id: int, name: str = "urts_test_clock", real_time_factor: float | None = None):
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        super().__init__(domain_id, name)
        from rosgraph_msgs.msg import Clock

        from urts_common import topics

        self._clock_msg = Clock
        self.sim_time = 0.0
        self.real_time_factor = real_time_factor
        self.clock_pub = self.node.create_publisher(Clock, topics.CLOCK, 10)

    def on_step(self, sim_time: float) -> None:
        """Called after each clock step is published (subclasses publish the world's streams here)."""

    def advance(self, seconds: float, step: float = 0.05, on_step=None) -> None:
        """Sim time forward by ``seconds`` in steps of ``step``; ``on_step(t)`` after each step's clock."""
        from urts_common.conversions import to_time

        end = self.sim_time + seconds
        while self.sim_time < end - 1e-9:
            paced = time.monotonic() + (step / self.real_time_factor if self.real_time_factor else 0.0)
            self.sim_time += step
            self.clock_pub.publish(self._clock_msg(clock=to_time(self.sim_time)))
            self.on_step(self.sim_time)
            if on_step is not None:
                on_step(self.sim_time)
            self.executor.spin_once(timeout_sec=0.01)
            while time.monotonic() < paced:
                self.executor.spin_once(timeout_sec=max(paced - time.monotonic(), 0.0))

    def advance_until(self, predicate, limit: float, step: float = 0.05, on_step=None) -> float:
        """Advance until ``predicate()``; the sim time it took, or inf."""
        start = self.sim_time
        while self.sim_time - start < limit:
            self.advance(step, step, on_step)
            if predicate():
                return self.sim_time - start
        return float("inf")


def run_mission(scenario, out_dir, env, *args, timeout: float = 600, exit_code: int = 0) -> tuple[str, dict]:
    """Run the launcher on ``scenario`` until it ends; (its output, the run's summary.json). Asserts a clean
    run: ``exit_code`` (0: complete; 3: stopped at --duration), no traceback, no child left."""
    import json

    result = subprocess.run(
        launcher_cmd(scenario, "--out", str(out_dir), *args), env=env, capture_output=True, text=True, timeout=timeout
    )
    out = result.stdout + result.stderr
    assert result.returncode == exit_code, out[-6000:]
    assert "Traceback" not in out, out[out.index("Traceback") - 2000 :][:6000]
    assert not [p for p in child_pids(out) if pid_alive(p)], "orphan child processes"
    return out, json.loads((Path(out_dir) / "summary.json").read_text())


#: s from the signal to the last child's exit (the launcher's "every node stopped" line): the issue's promise
STOP_LIMIT_S = 5.0
#: s from the signal to the launcher's own exit: the nodes' stop, then the summary, report.json and mission.png
#: written (under a loaded host, 35-40 % of its CPU stolen, that took a run 5.8 s in all)
EXIT_LIMIT_S = 10.0


def signal_and_wait(launcher, sig=signal.SIGINT, timeout: float = 60.0) -> tuple:
    """Send ``sig`` to a launcher started with its output piped; ``(output, seconds from the signal to its
    exit)``."""
    t0 = time.monotonic()
    launcher.send_signal(sig)
    out, _ = launcher.communicate(timeout=timeout)
    return out, time.monotonic() - t0


def assert_stopped_in_time(launcher_output: str, exited_in: float, label: str = "") -> None:
    """The nodes stopped within STOP_LIMIT_S of the signal (the launcher's own count) and the launcher exited
    within EXIT_LIMIT_S (``exited_in``, measured by the caller)."""
    import re

    nodes_stopped = re.search(r"every node stopped (\d+\.\d+) s after the stop began", launcher_output)
    tail = launcher_output[-3000:]
    assert nodes_stopped, f"{label}: no stop time reported\n{tail}"
    assert float(nodes_stopped.group(1)) < STOP_LIMIT_S, f"{label}: the nodes took {nodes_stopped.group(1)} s\n{tail}"
    assert exited_in < EXIT_LIMIT_S, f"{label}: the launcher exited {exited_in:.1f} s after the signal\n{tail}"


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


def check_recording(path, sim_time: float, agents: list):
    """run.mcap, read back by the mcap_ros2 decoder (not ours): the map once, every lockstep period of the run
    in each agent's odom and measurement and every CLOCK_PERIOD_S in /clock, in order, the first period 0. A
    period is published more than once only at t_0 (the sim re-publishes it until every controller answers),
    and the last one or two may be cut short by the stop."""
    from mcap_ros2.reader import read_ros2_messages

    from urts_sim_bridge.core.cadence import CLOCK_PERIOD_S

    stamps = {}
    with open(path, "rb") as stream:
        for m in read_ros2_messages(
            stream, topics=["/clock", "/map"] + [f"{ns}/{kind}" for ns in agents for kind in ("odom", "measurement")]
        ):
            stamp = m.ros_msg.clock if m.channel.topic == "/clock" else m.ros_msg.header.stamp
            stamps.setdefault(m.channel.topic, []).append(round(stamp.sec + stamp.nanosec * 1e-9, 3))
    assert len(stamps.pop("/map")) == 1
    for topic, got in stamps.items():
        period = CLOCK_PERIOD_S if topic == "/clock" else 0.01
        periods = round(sim_time / period)
        repeats = len(got) - len(set(got))
        unique = sorted(set(got))
        assert got == sorted(got) and unique[0] == 0.0 and got.count(0.0) == repeats + 1, (topic, got[:10])
        assert unique == [round(period * k, 3) for k in range(len(unique))], f"{topic}: a period is missing"
        # sim_time is the launcher's, read from /clock: up to a /clock period behind the last odometry
        late = round(CLOCK_PERIOD_S / period)
        assert periods - 2 <= len(unique) - 1 <= periods + 1 + late, (topic, len(unique), periods)
    check_rosbags_reads(path, {topic: len(got) for topic, got in stamps.items()}, agents)


def check_rosbags_reads(path, counts, agents: list):
    """The rosbags package (another independent reader, with its own parser of the file's ros2msg schemas)
    opens run.mcap: the same message count on each lockstep topic as mcap_ros2 found, the map once, and our
    own message types decoded."""
    from rosbags.highlevel import AnyReader

    seen, mission = {}, None
    with AnyReader([path]) as reader:
        for connection, _, raw in reader.messages():
            seen[connection.topic] = seen.get(connection.topic, 0) + 1
            if connection.topic == "/mission" and mission is None:
                mission = reader.deserialize(raw, connection.msgtype)
    assert {topic: seen.get(topic, 0) for topic in counts} == counts
    assert seen["/map"] == 1
    assert mission is not None and mission.agents == agents
