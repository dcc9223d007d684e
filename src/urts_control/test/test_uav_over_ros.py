"""Acceptance over ROS (issue 3, "In pybullet over ROS"): the real sim_bridge and the real controller node.

One UAV in pybullet, in lockstep with its controller over DDS, under wind
gusts and a false-data-injection attack on its x position sensor. The test
publishes a smooth waypoint reference (take off to 2 m, hover, three
waypoints, hover; r, r', r'' from urts_motion.core.flight) and checks, from
the sim's ground-truth odom and the node's fault_estimate: the UAV reaches
the altitude, its RMS position error stays under a bound, the attack is
estimated during its window (and not outside it), and the lockstep misses
hardly any period once the controller runs.

Start order: the gains are synthesised into a fresh cache first, then the
sim starts, paused (it also holds t_0 until the controller's first answer),
and this test sees its odom, then the controller (gains from the cache); the
reference goes out as soon as the controller subscribes, and the sim is
unpaused once the controller has acknowledged it. Started the other way
round (the sim last), a loaded run's probe first saw the sim's odom 3.5-5.6
sim s in, after the take-off; without the pause, the probe saw the
controller's reader 8 sim s late in 1 of 8 local runs. Every period the sim closes on its watchdog
counts as a miss. The
reference starts at T_REFERENCE. The figures are printed (run with -s) and
recorded in docs/control_node.md.
"""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from support import RosProbe, free_domain_id  # noqa: E402
from trajectory_msgs.msg import MultiDOFJointTrajectory  # noqa: E402

from urts_common import conversions as cv  # noqa: E402
from urts_common import topics  # noqa: E402
from urts_common.urdf import QUAD_LANDING_HEIGHT  # noqa: E402
from urts_control.core.controller import sample_reference  # noqa: E402
from urts_control.core.deployment import ControllerParams, design_spec  # noqa: E402
from urts_control.core.design import design_gains  # noqa: E402
from urts_interfaces.msg import ControllerStatus, FaultEstimate  # noqa: E402
from urts_motion.core.flight import FlightParams, plan_flight  # noqa: E402

UAV = "/team_1/uav"
DOMAIN_ID = free_domain_id()
SPAWN = np.array([2.0, 2.0, QUAD_LANDING_HEIGHT])
ALTITUDE = 2.0
WAYPOINTS = [(2.0, 2.0, ALTITUDE), (4.0, 2.0, ALTITUDE), (4.0, 3.5, ALTITUDE), (2.5, 3.5, ALTITUDE)]
HOVER_S = 2.0  # after the take-off, before the waypoints
FINAL_HOVER_S = 1.0
#: sim s: the take-off starts here: the probe's slack to match the controller's streams once the sim runs (at
#: 1.0 s one CI run lost them; the sim runs slower on a loaded machine, so the slack grows with the load).
T_REFERENCE = 3.0
ATTACK = {"value": 0.5, "rise": 0.2}  # m on the x position measurement
RMS_BOUND_M = 0.05  # 3D position, ground truth vs reference, whole flight (measured 0.015 m, see the docs)
MAX_MISSES = 5  # lockstep periods the sim had to close on its watchdog (start-up discovery)


def flight_reference():
    """(times, r (K, 4), r' (K, 4), r'' (K, 4)), attack window (start, stop) and the end time, all absolute sim s."""
    params = FlightParams(yaw_mode="fixed", fixed_yaw=0.0)
    takeoff = plan_flight(np.array([SPAWN, WAYPOINTS[0]]), params)
    tour = plan_flight(np.array(WAYPOINTS), params)
    tour_start = takeoff.t[-1] + HOVER_S
    tour_start += T_REFERENCE
    segments = [(takeoff, T_REFERENCE), (tour, tour_start)]
    times = np.concatenate([plan.t + t0 for plan, t0 in segments])
    r = np.vstack([plan.r for plan, _ in segments])
    rd = np.vstack([np.column_stack((plan.velocity, plan.yaw_rate)) for plan, _ in segments])
    rdd = np.vstack([np.column_stack((plan.acceleration, plan.yaw_acceleration)) for plan, _ in segments])
    # the attack covers the end of the hover and the first leg of the tour
    attack = (T_REFERENCE + takeoff.t[-1] + 0.5, tour_start + 2.0)
    return (times, r, rd, rdd), attack, tour_start + tour.t[-1] + FINAL_HOVER_S


def reference_message(reference):
    times, r, rd, rdd = reference
    return cv.make_uav_trajectory(cv.to_time(0.0), times, r[:, :3], r[:, 3], rd[:, :3], rd[:, 3], rdd[:, :3], rdd[:, 3])


def scenario(attack, duration):
    return {
        "name": "uav_over_ros",
        "seed": 3,
        "duration": float(duration),
        "area": {"size": [8.0, 8.0], "map_resolution": 0.2},
        "physics": {"dt": 0.001, "control_period": 0.01, "watchdog": 0.5},
        "wind": {"mean": [0.3, 0.0, 0.0], "gust_amplitude": [0.4, 0.4, 0.1], "gust_period": 4.0},
        "control": {"mode": "ftc"},
        "teams": [
            {"agents": [{"type": "uav", "spawn": [float(SPAWN[0]), float(SPAWN[1]), 0.0], "flight_altitude": ALTITUDE}]}
        ],
        "faults": [
            {
                "agent": UAV,
                "target": "sensor",
                "channels": [0],
                "profile": {
                    "kind": "attack",
                    "value": ATTACK["value"],
                    "start": float(attack[0]),
                    "stop": float(attack[1]),
                    "rise": ATTACK["rise"],
                },
            }
        ],
    }


class Observer(RosProbe):
    """The test's node: publishes the reference, records ground truth, fault estimates and the sim's diagnostics."""

    poll_s = 0.02

    def __init__(self):
        super().__init__(DOMAIN_ID, "uav_acceptance")
        qos = topics.qos_profiles()
        # best-effort as published, but a deep reader queue: a probe slowed by a busy CI machine drops nothing
        qos["sensor"].depth = 1000
        self.reference_pub = self.node.create_publisher(
            MultiDOFJointTrajectory, f"{UAV}/{topics.REFERENCE}", qos["lockstep"]
        )
        self.odom, self.faults, self.diagnostics, self.status = [], [], [], []
        self.node.create_subscription(Odometry, f"{UAV}/{topics.ODOM}", self._on_odom, qos["sensor"])
        self.fault_sub = self.node.create_subscription(
            FaultEstimate, f"{UAV}/{topics.FAULT_ESTIMATE}", self._on_fault, qos["sensor"]
        )
        self.status_sub = self.node.create_subscription(
            ControllerStatus,
            f"{UAV}/{topics.CONTROLLER_STATUS}",
            lambda m: self.status.append((cv.seconds(m.header.stamp), m)),
            qos["sensor"],
        )
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics, qos["events"])

    def _on_odom(self, msg):
        t, position, *_ = cv.odometry_to_arrays(msg)
        self.odom.append((t, *position))

    def _on_fault(self, msg):
        channel = list(msg.sensor_channels).index("position.x")
        self.faults.append((cv.seconds(msg.header.stamp), msg.sensor[channel]))

    def _on_diagnostics(self, msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if "missed_steps" in values:
                self.diagnostics.append((time.monotonic(), float(values["sim_time"]), int(values["missed_steps"])))

    def unpause_sim(self):
        """Set the sim's ``paused`` parameter false; returns once the sim has taken it."""
        client = AsyncParameterClient(self.node, "sim_bridge")
        assert client.wait_for_services(timeout_sec=30), "the sim's parameter services never showed up"
        future = client.set_parameters([Parameter("paused", value=False)])
        self.executor.spin_until_future_complete(future, timeout_sec=30)
        assert future.done() and future.result().results[0].successful, f"the sim did not unpause: {future.result()}"


def stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.communicate(timeout=10)[0]
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()[0]


def test_uav_takes_off_hovers_follows_waypoints_and_estimates_the_attack(tmp_path):
    reference, attack, end = flight_reference()
    scenario_file = tmp_path / "uav_over_ros.yaml"
    scenario_file.write_text(yaml.safe_dump(scenario(attack, end)))
    env = dict(
        os.environ,
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_DOMAIN_ID=str(DOMAIN_ID),
        URTS_CACHE_DIR=str(tmp_path / "cache"),
    )
    ros_args = ["--ros-args", "-p", f"scenario_file:={scenario_file}", "-p", "use_sim_time:=true"]
    wall_start = time.monotonic()
    synthesis = design_gains(design_spec("uav", ControllerParams.for_kind("uav"))[0], tmp_path / "cache" / "gains")
    sim = subprocess.Popen(
        [sys.executable, "-m", "urts_sim_bridge.node", *ros_args, "-p", "lockstep:=true", "-p", "paused:=true"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    controller = None
    probe = Observer()
    try:
        # The sim starts paused and holds t_0 until the controller's first answer, so the probe sees the odom from
        # the start. The reference goes out once the controller subscribes and the sim runs only once the
        # controller has acknowledged it: seeing the controller's reader does not mean the controller sees the
        # probe's writer, and one CI run's controller got its reference, sent once, after the attack had begun.
        assert probe.spin_until(lambda: probe.odom, 30), f"no odom from the sim: {sim.poll()}"
        controller = subprocess.Popen(
            [sys.executable, "-m", "urts_control.node", *ros_args, "-r", f"__ns:={UAV}"],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        assert probe.spin_until(lambda: probe.reference_pub.get_subscription_count() > 0, 60), (
            f"controller never subscribed: {controller.poll()}"
        )
        probe.reference_pub.publish(reference_message(reference))
        assert probe.reference_pub.wait_for_all_acked(rclpy.duration.Duration(seconds=30)), (
            "the controller never acknowledged the reference"
        )
        probe.spin_until(lambda: False, 0.3)
        assert probe.odom[-1][0] == 0.0, f"the paused sim ran to {probe.odom[-1][0]} s"
        probe.unpause_sim()
        assert probe.spin_until(
            lambda: (
                probe.fault_sub.get_publisher_count() > 0
                and probe.status_sub.get_publisher_count() > 0
                and probe.status
            ),
            30,
        ), "controller streams not seen"
        flight_wall = time.monotonic()
        flight_sim = probe.odom[-1][0]
        finished = probe.spin_until(
            lambda: probe.odom[-1][0] >= end or sim.poll() is not None or controller.poll() is not None, 60
        )
        flight_wall = time.monotonic() - flight_wall
        probe.spin_until(lambda: probe.diagnostics and probe.diagnostics[-1][1] >= end - 0.5, 3.0)
        assert finished and probe.odom[-1][0] >= end, (stop(controller), stop(sim))
    finally:
        probe.close()
        controller_log = stop(controller) if controller is not None else ""
        sim_log = stop(sim)
    total_wall = time.monotonic() - wall_start

    odom = np.array(probe.odom)
    flight = odom[odom[:, 0] <= end]
    assert len(flight) > 0.5 * end / 0.01, f"only {len(flight)} odom samples"
    wanted = np.array([sample_reference(*reference, t)[0][:3] for t in flight[:, 0]])
    error = np.linalg.norm(flight[:, 1:4] - wanted, axis=1)
    rms = float(np.sqrt(np.mean(error**2)))
    takeoff_end = attack[0] - 0.5
    hover = flight[(flight[:, 0] > takeoff_end + 0.3) & (flight[:, 0] < attack[0])]
    assert flight[0, 0] < T_REFERENCE, f"the probe missed the take-off: first odom at {flight[0, 0]:.2f} s"
    tracking = [t for t, m in probe.status if m.mode != "hold"]
    assert tracking and tracking[0] < T_REFERENCE + 0.5, (
        f"the controller did not take off with the reference (first status out of hold: {tracking[:1]}; "
        f"statuses seen {probe.status[0][0]:.2f}-{probe.status[-1][0]:.2f} s; max z {flight[:, 3].max():.2f} m)"
    )
    faults = np.array(probe.faults)
    edge = 3 * ATTACK["rise"]  # the attack's logistic edges are centred on start and stop
    during = faults[(faults[:, 0] > attack[0] + edge + 0.5) & (faults[:, 0] < attack[1] - edge)][:, 1]
    before = faults[(faults[:, 0] > T_REFERENCE) & (faults[:, 0] < attack[0] - edge)][:, 1]
    after = faults[faults[:, 0] > attack[1] + edge + 1.0][:, 1]
    in_window = (flight[:, 0] > attack[0]) & (flight[:, 0] < attack[1] + 1.0)
    rms_attack = float(np.sqrt(np.mean(error[in_window] ** 2)))
    per_second = round(1.0 / ControllerParams.status_period)  # fault estimates a sim s (the status period's)
    assert min(len(before), len(during), len(after)) >= per_second, (
        f"fault estimates missing: {len(before)} before, {len(during)} during, {len(after)} after the attack"
    )
    first_status = probe.status[0][0]  # as the probe saw it: its best-effort stream may match after t_0
    step_ms = np.array([m.step_time_ms for _, m in probe.status if m.mode != "hold"])
    # before the controller's first answer, the sim ticked on its watchdog: one miss per period, by design
    # the sim holds t_0 until the controller's first answer, so every period it closed on its watchdog counts
    misses = probe.diagnostics[-1][2] if probe.diagnostics else None
    rtf = (probe.odom[-1][0] - flight_sim) / flight_wall
    print(
        f"\nUAV over ROS: {end:.1f} sim s in {flight_wall:.1f} wall s (real-time factor {rtf:.2f}; "
        f"test wall {total_wall:.1f} s); RMS 3D position error {rms:.3f} m (max {error.max():.3f} m; "
        f"{rms_attack:.3f} m from the attack's start to 1 s after its end); "
        f"hover altitude {hover[:, 3].mean():.3f} m; x-attack {ATTACK['value']} m estimated as "
        f"{during.mean():.3f} +- {during.std():.3f} m in its window, |f2_x| before <= {np.abs(before).max():.3f}, "
        f"after <= {np.abs(after).max():.3f}; lockstep misses {misses}; first status seen at "
        f"{first_status:.2f} s; "
        f"gains synthesised in {synthesis.synthesis_time_s:.1f} s; "
        f"node callback {np.median(step_ms):.2f} ms median, {np.percentile(step_ms, 95):.2f} ms p95"
    )

    assert abs(hover[:, 3].mean() - ALTITUDE) < 0.05 and flight[:, 3].max() > ALTITUDE - 0.05, "altitude not reached"
    assert rms < RMS_BOUND_M, f"RMS position error {rms:.3f} m >= {RMS_BOUND_M} m"
    assert rms_attack < RMS_BOUND_M, f"the attack moved the UAV: RMS {rms_attack:.3f} m"
    assert abs(during.mean() - ATTACK["value"]) < 0.1 * ATTACK["value"], (
        f"attack estimate {during.mean():.3f} m, true {ATTACK['value']} m"
    )
    assert np.abs(during - ATTACK["value"]).max() < 0.3 * ATTACK["value"]
    assert np.abs(before).max() < 0.1 * ATTACK["value"], "sensor fault estimated before the attack"
    assert np.abs(after).max() < 0.1 * ATTACK["value"], "estimate stays after the attack"
    assert misses is not None and misses <= MAX_MISSES, f"{misses} lockstep misses\n{sim_log[-2000:]}"
    assert "gains from cache" in controller_log
