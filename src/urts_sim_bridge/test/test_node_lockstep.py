"""sim_bridge over real DDS: lockstep advances one period per full answer set, the watchdog counts misses.

The node runs in its own process (lockstep on, watchdog 0.3 s) on a private
domain; this test is the "controllers": it answers each measurement with a
command echoing its stamp, then stops answering (all agents, then one).
"""

import math
import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from nav_msgs.msg import OccupancyGrid, Odometry  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from support import RosProbe, free_domain_id  # noqa: E402

from urts_common import topics  # noqa: E402
from urts_common.robots import (  # noqa: E402
    BIPED_JOINT_NAMES,  # noqa: E402
    UAV_COMMAND_NAMES,  # noqa: E402
)
from urts_interfaces.msg import ActuatorCommand, ContactState  # noqa: E402
from urts_sim_bridge.core.cadence import CLOCK_PERIOD_S  # noqa: E402

UAV, BIPED = "/team_1/uav", "/team_1/biped_2"
PERIOD_NS = 10_000_000
WATCHDOG = 0.3

SCENARIO = {
    "name": "lockstep_test",
    "area": {"size": [10.0, 10.0], "map_resolution": 0.1},
    "physics": {"dt": 0.001, "control_period": PERIOD_NS * 1e-9, "watchdog": WATCHDOG},
    "teams": [{"agents": [{"type": "uav", "spawn": [2.0, 2.0, 0.0]}, {"type": "biped", "spawn": [4.0, 2.0, 0.0]}]}],
    "obstacles": [{"type": "box", "center": [7.0, 7.0], "size": [1.0, 1.0, 1.0]}],
    "control": {"biped_actuation": "torque"},  # the fake controllers answer with zero efforts
}


def ns_of(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class FakeControllers(RosProbe):
    """Answers each agent's measurement with a zero command stamped t_k, while told to."""

    poll_s = 0.02

    def __init__(self, domain_id: int):
        super().__init__(domain_id, "fake_controllers")
        qos = topics.qos_profiles()
        self.answering = set()
        self.effort = 0.0  # what every answer carries in each effort
        self.last_odom = {}
        self.stamps = {UAV: [], BIPED: []}  # (wall, t_k ns) per measurement received
        self.diagnostics = []  # (wall, step, {agent: misses})
        self.clock, self.odom, self.contact, self.maps = [], {UAV: 0, BIPED: 0}, [], []
        self.throttled_odom = {UAV: [], BIPED: []}  # t_k ns of each odom/throttled
        self.names = {UAV: list(UAV_COMMAND_NAMES), BIPED: list(BIPED_JOINT_NAMES)}
        self.pubs = {
            ns: self.node.create_publisher(ActuatorCommand, f"{ns}/{topics.COMMAND}", qos["lockstep"])
            for ns in self.names
        }
        for ns, kind in ((UAV, Odometry), (BIPED, JointState)):
            self.node.create_subscription(
                kind, f"{ns}/{topics.MEASUREMENT}", lambda m, ns=ns: self._on_measurement(ns, m), qos["lockstep"]
            )
            self.node.create_subscription(
                Odometry, f"{ns}/{topics.ODOM}", lambda m, ns=ns: self._on_odom(ns, m), qos["sensor"]
            )
            self.node.create_subscription(
                Odometry,
                f"{ns}/{topics.ODOM_THROTTLED}",
                lambda m, ns=ns: self.throttled_odom[ns].append(ns_of(m.header.stamp)),
                qos["sensor"],
            )
        self.node.create_subscription(ContactState, f"{BIPED}/{topics.CONTACT}", self.contact.append, qos["sensor"])
        self.node.create_subscription(Clock, topics.CLOCK, lambda m: self.clock.append(ns_of(m.clock)), qos["sensor"])
        self.node.create_subscription(OccupancyGrid, topics.MAP, self.maps.append, qos["map"])
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics, qos["events"])

    def _on_odom(self, ns, msg):
        self.odom[ns] += 1
        self.last_odom[ns] = msg

    def _on_measurement(self, ns, msg):
        self.stamps[ns].append((time.monotonic(), ns_of(msg.header.stamp)))
        if ns in self.answering:
            self.answer(ns, msg.header.stamp)

    def answer(self, ns, stamp):
        msg = ActuatorCommand(name=self.names[ns], effort=[self.effort] * len(self.names[ns]))
        msg.header.stamp = stamp
        self.pubs[ns].publish(msg)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if "step" in values:
                misses = {ns: int(values[f"missed_steps{ns}"]) for ns in (UAV, BIPED)}
                self.diagnostics.append((time.monotonic(), int(values["step"]), misses))

    def start_answering(self, agents):
        self.answering = set(agents)
        for ns in agents:  # the period in progress is waiting for us
            if self.stamps[ns]:
                msg_stamp = self.stamps[ns][-1][1]
                stamp = rclpy.time.Time(nanoseconds=msg_stamp).to_msg()
                self.answer(ns, stamp)

    def diagnostics_between(self, t0, t1):
        return [d for d in self.diagnostics if t0 <= d[0] <= t1]


@pytest.fixture
def sim_and_controllers(tmp_path):
    domain_id = free_domain_id()
    scenario = tmp_path / "lockstep.yaml"
    scenario.write_text(yaml.safe_dump(SCENARIO))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [
        sys.executable,
        "-m",
        "urts_sim_bridge.node",
        "--ros-args",
        "-p",
        f"scenario_file:={scenario}",
        "-p",
        "lockstep:=true",
        "-p",
        "use_sim_time:=true",
    ]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    controllers = FakeControllers(domain_id)
    try:
        yield proc, controllers
    finally:
        controllers.close()
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def consecutive(stamps):
    return all(b - a == PERIOD_NS for a, b in zip(stamps, stamps[1:]))


def test_lockstep_answers_and_watchdog(sim_and_controllers):
    proc, ctl = sim_and_controllers
    matched = ctl.spin_until(
        lambda: (
            all(ctl.stamps[ns] for ns in ctl.names) and all(p.get_subscription_count() > 0 for p in ctl.pubs.values())
        ),
        timeout=60,
    )
    assert matched, f"sim_bridge never showed up: {proc.poll()} {proc.stdout.read() if proc.poll() is not None else ''}"

    # Phase A: every agent answers at once -> one period per answer set, no misses, far faster than the watchdog.
    ctl.start_answering([UAV, BIPED])
    a_start = time.monotonic()
    ctl.spin(3.0)
    a_end = time.monotonic()
    for ns in ctl.names:
        seen = [t for w, t in ctl.stamps[ns] if a_start <= w <= a_end]
        assert len(seen) > 30, f"{ns}: only {len(seen)} periods in 3 s while answering"
        assert consecutive(seen), f"{ns}: stamps skip or repeat while answering"
    diag_a = ctl.diagnostics_between(a_start + 0.2, a_end)
    assert len(diag_a) >= 2
    (_, step0, miss0), (_, step1, miss1) = diag_a[0], diag_a[-1]
    assert step1 > step0 and miss1 == miss0, "misses counted although every controller answered"

    # Phase B: nobody answers -> the watchdog advances one period per 0.3 s and counts a miss per agent.
    ctl.start_answering([])
    b_start = time.monotonic()
    ctl.spin(2.5)
    b_end = time.monotonic()
    # Skip the first watchdog period: this probe may still be draining phase A's burst of messages.
    walls = [w for w, _ in ctl.stamps[UAV] if b_start + WATCHDOG + 0.1 <= w <= b_end]
    assert 3 <= len(walls) <= 8
    assert all(b - a >= WATCHDOG - 0.02 for a, b in zip(walls, walls[1:])), "advanced before the watchdog expired"
    assert consecutive([t for w, t in ctl.stamps[UAV] if b_start <= w <= b_end])
    diag_b = ctl.diagnostics_between(b_start + 0.4, b_end)
    assert len(diag_b) >= 2
    (_, step0, miss0), (_, step1, miss1) = diag_b[0], diag_b[-1]
    assert step1 > step0
    for ns in (UAV, BIPED):
        assert miss1[ns] - miss0[ns] == step1 - step0

    # Phase C: only the UAV answers -> the biped alone is counted, the sim still waits for the watchdog.
    ctl.start_answering([UAV])
    c_start = time.monotonic()
    ctl.spin(2.5)
    c_end = time.monotonic()
    diag_c = ctl.diagnostics_between(c_start + 0.4, c_end)
    assert len(diag_c) >= 2
    (_, step0, miss0), (_, step1, miss1) = diag_c[0], diag_c[-1]
    assert step1 > step0
    assert miss1[UAV] == miss0[UAV] and miss1[BIPED] - miss0[BIPED] == step1 - step0

    # The rest of the graph: /clock on its own grid of t_k (core.cadence), odom and contact flow, /map arrived
    # (latched).
    clock_ns = round(CLOCK_PERIOD_S * 1e9)
    ticks = sorted(set(ctl.clock))[-5:]
    assert all(b - a == clock_ns for a, b in zip(ticks, ticks[1:])), ticks
    assert ctl.odom[UAV] > 10 and ctl.odom[BIPED] > 10 and ctl.contact
    period_ns = round(topics.ODOM_THROTTLED_PERIOD_S * 1e9)
    for ns in (UAV, BIPED):  # the throttled odometry: every 0.1 sim s, on that grid
        stamps = sorted(set(ctl.throttled_odom[ns]))
        assert len(stamps) >= 3 and all(t % period_ns == 0 for t in stamps), stamps
        assert max(b - a for a, b in zip(stamps, stamps[1:])) == period_ns, stamps
    assert ctl.maps and ctl.maps[0].info.width == 100 and any(v == 100 for v in ctl.maps[0].data)
    assert proc.poll() is None, "sim_bridge died"


def test_non_finite_commands_are_answers_but_never_reach_the_physics(sim_and_controllers):
    proc, ctl = sim_and_controllers
    assert ctl.spin_until(
        lambda: (
            all(ctl.stamps[ns] for ns in ctl.names) and all(p.get_subscription_count() > 0 for p in ctl.pubs.values())
        ),
        timeout=60,
    ), "sim_bridge never showed up"
    ctl.effort = float("nan")
    ctl.start_answering([UAV, BIPED])
    start = time.monotonic()
    ctl.spin(2.0)
    seen = [t for w, t in ctl.stamps[UAV] if w >= start]
    assert len(seen) > 30 and consecutive(seen), "a NaN answer must still close the period (it is an answer)"
    misses = [d[2] for d in ctl.diagnostics if d[0] >= start + 0.3]
    assert misses and misses[-1] == misses[0], "NaN answers were counted as misses"
    count = ctl.odom[UAV]
    assert ctl.spin_until(lambda: ctl.odom[UAV] > count, timeout=5)
    for ns in (UAV, BIPED):
        pose = ctl.last_odom[ns].pose.pose
        values = [pose.position.x, pose.position.y, pose.position.z, pose.orientation.w]
        assert all(math.isfinite(v) for v in values), f"{ns}: NaN reached the physics: {values}"
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=10)
    assert "command: message rejected" in out and "is not finite: the last command is held" in out
