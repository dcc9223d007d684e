"""Run urts_planning nodes as real processes over loopback DDS, with a sim clock driven by the test."""
import os
import signal
import subprocess
import sys

from rosgraph_msgs.msg import Clock

from support import RosProbe  # the project's shared probe (tests/support.py)
from urts_common.conversions import to_time


def node_env(domain_id: int) -> dict:
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def start_node(module: str, name: str, domain_id: int, namespace: str = "", params: dict = None) -> subprocess.Popen:
    args = ["--ros-args", "-r", f"__node:={name}", "-p", "use_sim_time:=true"]
    if namespace:
        args += ["-r", f"__ns:={namespace}"]
    for key, value in (params or {}).items():
        text = ("true" if value else "false") if isinstance(value, bool) else (
            "[" + ",".join(f"'{v}'" for v in value) + "]" if isinstance(value, list) else str(value))
        args += ["-p", f"{key}:={text}"]
    code = f"import sys; from {module} import main; sys.exit(main())"
    return subprocess.Popen([sys.executable, "-c", code, *args], env=node_env(domain_id),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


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


class SimClockProbe(RosProbe):
    """A probe that also owns /clock: ``advance`` steps sim time while spinning."""

    def __init__(self, domain_id: int, name: str = "urts_planning_probe"):
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        super().__init__(domain_id, name)
        self.sim_time = 0.0
        self.clock_pub = self.node.create_publisher(Clock, "/clock", 10)

    def advance(self, seconds: float, step: float = 0.05, on_step=None) -> None:
        """Sim time forward by ``seconds`` at about one step per wall 10 ms (nodes need wall time to react)."""
        end = self.sim_time + seconds
        while self.sim_time < end - 1e-9:
            self.sim_time += step
            self.clock_pub.publish(Clock(clock=to_time(self.sim_time)))
            if on_step is not None:
                on_step(self.sim_time)
            self.executor.spin_once(timeout_sec=0.01)

    def advance_until(self, predicate, limit: float, step: float = 0.05, on_step=None) -> float:
        """Advance until ``predicate()``; returns the sim time it took (or inf)."""
        start = self.sim_time
        while self.sim_time - start < limit:
            self.advance(step, step, on_step)
            if predicate():
                return self.sim_time - start
        return float("inf")
