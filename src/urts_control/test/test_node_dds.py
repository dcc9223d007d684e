"""The controller node alone over real DDS: lockstep answers, hold, tracking, missed steps, gain cache, errors.

The node runs in its own process on a private domain (140-159) with a fresh
gain cache ($URTS_CACHE_DIR); this test plays the sim: it publishes a UAV
measurement stamped t_k and waits for the command stamped t_k before the
next one, as the sim bridge's lockstep does.
"""
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
from nav_msgs.msg import Odometry  # noqa: E402
from trajectory_msgs.msg import MultiDOFJointTrajectory  # noqa: E402

from urts_common import conversions as cv  # noqa: E402
from urts_common import topics  # noqa: E402
from urts_common.robots import QUADROTOR_PRESETS  # noqa: E402
from urts_common.urdf import QUAD_LANDING_HEIGHT  # noqa: E402
from urts_interfaces.msg import ActuatorCommand, ControllerStatus, FaultEstimate  # noqa: E402

UAV = "/team_1/uav"
PERIOD_NS = 10_000_000
WEIGHT = QUADROTOR_PRESETS["default"].mass * QUADROTOR_PRESETS["default"].gravity
SCENARIO = {
    "name": "controller_node_test",
    "area": {"size": [10.0, 10.0], "map_resolution": 0.1},
    "physics": {"dt": 0.001, "control_period": PERIOD_NS * 1e-9, "watchdog": 0.5},
    "teams": [{"agents": [{"type": "uav", "spawn": [2.0, 2.0, 0.0]}]}],
}
DOMAINS = iter(range(140, 150))


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """(scenario path, environment with a fresh gain cache); the cache is shared by this module's tests."""
    root = tmp_path_factory.mktemp("controller_node")
    scenario = root / "scenario.yaml"
    scenario.write_text(yaml.safe_dump(SCENARIO))
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", URTS_CACHE_DIR=str(root / "cache"))
    return scenario, env


def start_controller(scenario, env, domain_id, namespace=UAV, **params):
    args = ["--ros-args", "-r", f"__ns:={namespace}", "-p", f"scenario_file:={scenario}", "-p", "use_sim_time:=true"]
    for key, value in params.items():
        args += ["-p", f"{key}:={value}"]
    return subprocess.Popen([sys.executable, "-m", "urts_control.node", *args],
                            env=dict(env, ROS_DOMAIN_ID=str(domain_id)), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def stop(proc):
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out


def stamp_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class FakeSim:
    """Publishes the UAV's measurement stamped t_k and waits for the controller's command stamped t_k."""

    def __init__(self, domain_id):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("fake_sim", context=self.context)
        qos = topics.qos_profiles()
        self.measurement_pub = self.node.create_publisher(Odometry, f"{UAV}/{topics.MEASUREMENT}", qos["lockstep"])
        self.reference_pub = self.node.create_publisher(MultiDOFJointTrajectory, f"{UAV}/{topics.REFERENCE}",
                                                        qos["lockstep"])
        self.commands, self.status, self.faults = {}, {}, {}
        self.command_sub = self.node.create_subscription(
            ActuatorCommand, f"{UAV}/{topics.COMMAND}", self._on_command, qos["lockstep"])
        self.node.create_subscription(ControllerStatus, f"{UAV}/{topics.CONTROLLER_STATUS}",
                                      lambda m: self.status.__setitem__(stamp_ns(m.header.stamp), m), qos["sensor"])
        self.node.create_subscription(FaultEstimate, f"{UAV}/{topics.FAULT_ESTIMATE}",
                                      lambda m: self.faults.__setitem__(stamp_ns(m.header.stamp), m), qos["sensor"])
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_command(self, msg):
        self.commands[stamp_ns(msg.header.stamp)] = (time.monotonic(), msg)

    def spin_until(self, condition, timeout):
        end = time.monotonic() + timeout
        while not condition() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
        return condition()

    def wait_for_controller(self, timeout):
        return self.spin_until(lambda: self.measurement_pub.get_subscription_count() > 0
                               and self.command_sub.get_publisher_count() > 0, timeout)

    def exchange(self, k, position, velocity=(0.0, 0.0, 0.0)):
        """Publish measurement k; return (command effort by name, wall latency s) once answered."""
        t_ns = k * PERIOD_NS
        sent = time.monotonic()
        self.measurement_pub.publish(cv.make_odometry(cv.to_time(t_ns * 1e-9), position, (0.0, 0.0, 0.0, 1.0),
                                                      velocity, (0.0, 0.0, 0.0), child_frame_id="team_1/uav/base_link"))
        assert self.spin_until(lambda: t_ns in self.commands, 5.0), f"no command for t_k = {t_ns} ns"
        received, msg = self.commands[t_ns]
        return dict(zip(msg.name, msg.effort)), received - sent

    def status_at(self, k, timeout=2.0):
        self.spin_until(lambda: k * PERIOD_NS in self.status, timeout)
        return self.status.get(k * PERIOD_NS)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def climb_reference(t0, position):
    """Hold ``position`` from t0 on (one point at rest): the node must track it."""
    return cv.make_uav_trajectory(cv.to_time(t0), [t0], [position], [0.0], [(0.0, 0.0, 0.0)], [0.0],
                                  [(0.0, 0.0, 0.0)], [0.0])


def test_uav_node_answers_lockstep_holds_tracks_and_restarts_from_cache(setup):
    scenario, env = setup
    domain_id = next(DOMAINS)
    proc = start_controller(scenario, env, domain_id)
    sim = FakeSim(domain_id)
    try:
        assert sim.wait_for_controller(60), f"controller never showed up: {proc.poll()}"
        # Airborne, at rest, no reference: hover where it is (thrust = weight + 0 drag, no torque), mode hold.
        hover = np.array([2.0, 2.0, 1.0])
        latencies = []
        for k in range(30):
            command, latency = sim.exchange(k, hover)
            latencies.append(latency)
        assert list(command) == ["thrust", "torque_x", "torque_y", "torque_z"]
        assert command["thrust"] == pytest.approx(WEIGHT, rel=0.02)
        assert max(abs(command[name]) for name in ("torque_x", "torque_y", "torque_z")) < 1e-3
        status = sim.status_at(29)
        assert status is not None and status.mode == "hold" and status.missed_steps == 0
        assert 0 < status.verified_hinf_norm <= status.attenuation_level * (1 + 1e-3)
        assert np.median(latencies) < PERIOD_NS * 1e-9, f"median answer {np.median(latencies) * 1e3:.1f} ms"
        assert sim.faults, "no fault_estimate"
        fault = sim.faults[max(sim.faults)]
        assert list(fault.sensor_channels) == ["position.x", "position.y", "position.z"]
        assert len(fault.actuator) == 6 and np.allclose(fault.sensor, 0.0, atol=1e-6)

        # A period the sim never showed this controller (t_30 skipped) is one missed step.
        sim.exchange(31, hover)
        assert sim.status_at(31).missed_steps == 1

        # A reference 1 m above: the node tracks it (mode ftc) and climbs with more than the weight.
        reference = climb_reference(0.32, hover + (0.0, 0.0, 1.0))
        sim.reference_pub.publish(reference)
        sim.spin_until(lambda: False, 0.3)  # let the reliable reference arrive before t_32
        thrust = [sim.exchange(k, hover)[0]["thrust"] for k in range(32, 52)]
        assert sim.status_at(51).mode == "ftc"
        assert thrust[-1] > 1.1 * WEIGHT

        # A non-finite measurement gets a zero command and a reset controller, and the node keeps answering.
        command, _ = sim.exchange(52, (2.0, float("nan"), 1.0))
        assert list(command.values()) == [0.0, 0.0, 0.0, 0.0]
        for k in range(53, 58):
            command, _ = sim.exchange(k, hover)
            assert all(np.isfinite(list(command.values()))) and command["thrust"] > WEIGHT
    finally:
        sim.close()
        out = stop(proc)
    assert re.search(r"synthesised in [\d.]+ s", out), out

    # Restart with the same spec: the gains come from the cache, and a landed UAV without a reference stays down.
    domain_id = next(DOMAINS)
    proc = start_controller(scenario, env, domain_id)
    sim = FakeSim(domain_id)
    try:
        assert sim.wait_for_controller(30), f"controller never showed up: {proc.poll()}"
        for k in range(5):
            command, _ = sim.exchange(k, (2.0, 2.0, QUAD_LANDING_HEIGHT))
            assert all(value == 0.0 for value in command.values())
        assert sim.status_at(4).mode == "hold"
    finally:
        sim.close()
        out = stop(proc)
    loaded = re.search(r"gains from cache in ([\d.]+) s", out)
    assert loaded and float(loaded.group(1)) < 0.5, out


@pytest.mark.parametrize("params, cause", [
    ({"sensor_faults": "[integral.x]"}, "Assumption 4.1 fails"),
    ({"rho": 0.01}, "rho = 0.01 is not achievable"),
    ({"mode": "robust"}, "mode must be one of"),
], ids=["unobservable", "infeasible", "bad-mode"])
def test_a_spec_that_cannot_work_exits_2_naming_the_cause(setup, params, cause):
    scenario, env = setup
    proc = start_controller(scenario, env, next(DOMAINS), **params)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2, out
    assert "controller: error:" in out and cause in out, out


def test_an_agent_the_scenario_lacks_exits_2(setup):
    scenario, env = setup
    proc = start_controller(scenario, env, next(DOMAINS), namespace="/team_2/uav")
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 2 and "has no agent '/team_2/uav'" in out, out
