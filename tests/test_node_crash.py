"""Issue 13, item 2: a node killed mid-mission (SIGKILL) is noticed by the launcher within 1 s and handled by its
crash policy (urts_bringup.crash_policy).

* respawn: one biped's path planner, then its motion planner, then its controller are killed, one after the other
  once the previous one is back. Each comes back on the graph (a new publisher of its output topic), the controller
  with its gains from the design cache, and the biped walks on to its victim and serves it without a fall or a
  lockstep miss. The run stops at ``RESPAWN_RUN_S`` (the rest of the short mission completing is
  tests/test_mission_end_to_end.py's, without kills: the whole mission with the kills took 3.5 min of the suite).
* shutdown: with ``--on-crash controller=shutdown``, killing a controller stops every child within 5 s and the
  recording is finalised and readable.
"""

import json
import os
import re
import signal
import subprocess
import threading
import time

import pytest
from support import (
    SHORT_SCENARIO,
    STOP_LIMIT_S,
    RosProbe,
    check_recording_readable,
    child_pids,
    launcher_cmd,
    pid_alive,
)

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

AGENT = "/team_1/biped_2"
#: The nodes killed, in this order, each with a topic it publishes (a new publisher there is the respawn on the graph)
#: and the sim time of the kill: the biped walks to its victim from 1 s to about 13 s.
KILLED = (("path_planner", "plan", 3.0), ("motion_planner", "reference", 6.0), ("controller", "command", 9.0))
#: Sim time of the kill in the shutdown run: the biped's first steps.
SHUTDOWN_KILL_AT = 1.5
DETECT_LIMIT_S = 1.0
#: Sim seconds of the respawn run: biped_2 serves its victim at about 13.8 s, 14.2-16.2 s after the kills.
RESPAWN_RUN_S = 20.0
#: Wall seconds for the respawn run (about 1.5 min on a 2-core machine).
MISSION_TIMEOUT_S = 300


class LauncherOutput:
    """The launcher's output lines as they are read, each with the wall time (time.monotonic) it came."""

    def __init__(self, proc: subprocess.Popen):
        self.proc = proc
        self.lines = []
        self.lock = threading.Lock()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        for line in self.proc.stdout:
            with self.lock:
                self.lines.append((time.monotonic(), line.rstrip("\n")))

    def text(self) -> str:
        with self.lock:
            return "\n".join(line for _, line in self.lines)

    def wait_for(self, pattern: str, timeout: float, probe=None, since: float = 0.0):
        """(wall time, match) of the first line read after ``since`` that matches ``pattern``; spins ``probe`` (if
        any) while waiting. AssertionError with the output's tail at the timeout."""
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                found = next(
                    ((t, m) for t, m in ((t, regex.search(line)) for t, line in self.lines if t >= since) if m), None
                )
            if found:
                return found
            if self.proc.poll() is not None and not self.reader.is_alive():
                break
            if probe:
                probe.spin(0.05)
            else:
                time.sleep(0.05)
        raise AssertionError(f"no line matching {pattern!r} within {timeout:g} s:\n{self.text()[-6000:]}")


def start(env, tmp_path, *args) -> LauncherOutput:
    """The short mission with each node its own process: the policies here are the nodes' own."""
    proc = subprocess.Popen(
        launcher_cmd(SHORT_SCENARIO, "--out", str(tmp_path), "--compose", "none", *args),
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    return LauncherOutput(proc)


def started_pid(out: LauncherOutput, label: str, since: float = 0.0, timeout: float = 60.0) -> int:
    _, match = out.wait_for(rf"\[launcher\] started {re.escape(label)} \(pid (\d+)\)", timeout, since=since)
    return int(match.group(1))


def kill_and_time_detection(out: LauncherOutput, label: str, pid: int, probe=None) -> float:
    """SIGKILL ``pid``; the wall seconds until the launcher's line about its death is read."""
    killed_at = time.monotonic()
    os.kill(pid, signal.SIGKILL)
    noticed_at, _ = out.wait_for(
        rf"\[launcher\] {re.escape(label)} \(pid {pid}\) killed by SIGKILL", 10, probe, since=killed_at
    )
    return noticed_at - killed_at


class SimClock:
    """The latest /clock the probe has seen."""

    def __init__(self, probe: RosProbe):
        from rclpy.qos import qos_profile_sensor_data
        from rosgraph_msgs.msg import Clock

        self.probe = probe
        self.now = 0.0
        probe.node.create_subscription(Clock, "/clock", self._on_clock, qos_profile_sensor_data)

    def _on_clock(self, msg) -> None:
        self.now = max(self.now, msg.clock.sec + msg.clock.nanosec * 1e-9)

    def wait_until(self, sim_time: float, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while self.now < sim_time and time.monotonic() < deadline:
            self.probe.spin(0.05)
        assert self.now >= sim_time, f"sim time {self.now:.2f} s, not {sim_time} s, after {timeout:g} s"


def publisher_gids(probe: RosProbe, topic: str, node: str) -> set:
    return {
        bytes(info.endpoint_gid) for info in probe.node.get_publishers_info_by_topic(topic) if info.node_name == node
    }


def wait_for_new_publisher(probe: RosProbe, topic: str, node: str, old: set, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if publisher_gids(probe, topic, node) - old:
            return
        probe.spin(0.1)
    raise AssertionError(f"no new {node} publisher on {topic} within {timeout:g} s")


def domain_processes(domain_id: int) -> list:
    """Pids of the processes of this user whose environment has ROS_DOMAIN_ID=domain_id (a launcher's children)."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open(f"/proc/{entry}/environ", "rb") as f:
                if f"ROS_DOMAIN_ID={domain_id}".encode() in f.read().split(b"\0") and pid_alive(int(entry)):
                    found.append(int(entry))
        except OSError:  # gone, or another user's
            continue
    return found


def stop(out: LauncherOutput) -> None:
    if out.proc.poll() is None:
        out.proc.send_signal(signal.SIGINT)
        try:
            out.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            out.proc.kill()
            out.proc.wait()
    out.reader.join(timeout=5)


def events(log: str) -> str:
    """The lines that tell a failed run's story: kills, respawns, falls."""
    pattern = r"FALLEN|killed by|\] started .*pid|no command from|starting a node again"
    return "\n".join(line for line in log.splitlines() if re.search(pattern, line))


def test_a_respawned_path_planner_motion_planner_and_controller_resume_and_the_biped_serves_its_victim(
    ros_env, domain_id, tmp_path
):
    out = start(ros_env, tmp_path, "--no-record", "--duration", str(RESPAWN_RUN_S))
    detections = {}
    try:
        with RosProbe(domain_id) as probe:
            clock = SimClock(probe)
            pids = {name: started_pid(out, f"{AGENT}/{name}") for name, _, _ in KILLED}
            for name, topic, at in KILLED:
                clock.wait_until(at, timeout=240)
                label, topic = f"{AGENT}/{name}", f"{AGENT}/{topic}"
                old = publisher_gids(probe, topic, name)
                assert old, f"{name} is not on the graph before the kill"
                t_kill, killed_sim = time.monotonic(), clock.now
                detections[name] = kill_and_time_detection(out, label, pids[name], probe)
                pid = started_pid(out, label, since=t_kill, timeout=10)
                assert pid != pids[name]
                wait_for_new_publisher(probe, topic, name, old, timeout=90)
                if name == "controller":
                    out.wait_for(
                        rf"\[{re.escape(label)}\] .*controller ready: .* gains from cache", 60, probe, since=t_kill
                    )
                print(
                    f"{label}: killed at {killed_sim:.2f} sim s, noticed in {detections[name]:.3f} s, back on the "
                    f"graph {time.monotonic() - t_kill:.1f} s after the kill"
                )
        out.proc.wait(timeout=MISSION_TIMEOUT_S)
    finally:
        stop(out)
    log = out.text()
    (tmp_path / "launcher.log").write_text(log)
    assert max(detections.values()) < DETECT_LIMIT_S, detections
    assert out.proc.returncode == 3, f"{events(log)}\n...\n{log[-4000:]}"  # 3: stopped at RESPAWN_RUN_S
    assert "Traceback" not in log, log[-6000:]
    assert f"[{AGENT}/behavior] [INFO] NO_PATH" not in log, "a respawn stopped the biped for want of a plan"
    summary = json.loads((tmp_path / "summary.json").read_text())
    print(
        f"mission: {summary['end_reason']}; {summary['sim_time_s']} sim s in {summary['wall_time_s']} wall s, "
        f"falls {summary['falls']}, lockstep misses {summary['lockstep_misses']}; crashes: {summary['crashes']}"
    )
    served = {v["id"]: v for v in summary["victims"]}
    assert served["victim_1"].get("served_by") == AGENT, (served, events(log))
    assert summary["falls"] == 0 and summary["lockstep_misses"] == 0, events(log)
    assert [re.search(r"s: (\S+) \(", c).group(1) for c in summary["crashes"]] == [f"{AGENT}/{n}" for n, _, _ in KILLED]
    assert all(": respawn (respawn 1 of 3)" in c for c in summary["crashes"]), summary["crashes"]
    assert not [p for p in child_pids(log) if pid_alive(p)] and not domain_processes(domain_id), "orphan processes"


def test_under_the_shutdown_policy_a_killed_controller_stops_every_child_within_5_s_with_a_readable_recording(
    ros_env, domain_id, tmp_path
):
    label = f"{AGENT}/controller"
    out = start(ros_env, tmp_path, "--on-crash", "controller=shutdown")
    try:
        victim = started_pid(out, label)
        with RosProbe(domain_id) as probe:
            SimClock(probe).wait_until(SHUTDOWN_KILL_AT, timeout=240)
        pids = child_pids(out.text())
        killed_at = time.monotonic()
        detection = kill_and_time_detection(out, label, victim)
        while [p for p in pids if pid_alive(p)] and time.monotonic() - killed_at < 30:
            time.sleep(0.02)
        stopped_in = time.monotonic() - killed_at
        out.proc.wait(timeout=120)  # it builds report.html from the recording after the stop
    finally:
        stop(out)
    log = out.text()
    (tmp_path / "launcher.log").write_text(log)
    print(f"{label} killed: noticed in {detection:.3f} s, every child stopped in {stopped_in:.2f} s")
    assert detection < DETECT_LIMIT_S
    assert stopped_in < STOP_LIMIT_S, log[-4000:]
    assert out.proc.returncode == 1, log[-4000:]
    assert f"{label} (pid {victim}) killed by SIGKILL" in log and "stopping the run (policy shutdown)" in log
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["exit_code"] == 1 and "killed by SIGKILL" in summary["end_reason"], summary
    assert summary["crashes"] and ": shutdown (policy shutdown)" in summary["crashes"][0], summary["crashes"]
    check_recording_readable(tmp_path / "run.mcap", "shutdown after a crash", expect_messages=True)
    assert (tmp_path / "report.html").exists()
    assert not [p for p in child_pids(log) if pid_alive(p)] and not domain_processes(domain_id), "orphan processes"
