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

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

rclpy = pytest.importorskip("rclpy")
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from support import RosProbe, free_domain_id  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory  # noqa: E402

from urts_common import conversions as cv  # noqa: E402
from urts_common import topics  # noqa: E402
from urts_common.robots import BIPED_JOINT_NAMES, QUADROTOR_PRESETS  # noqa: E402
from urts_common.urdf import QUAD_LANDING_HEIGHT  # noqa: E402
from urts_control.core.controller import sample_reference  # noqa: E402
from urts_control.core.deployment import ControllerParams  # noqa: E402
from urts_interfaces.msg import ActuatorCommand, ContactState, ControllerStatus, FaultEstimate  # noqa: E402

UAV = "/team_1/uav"
PERIOD_NS = 10_000_000
WEIGHT = QUADROTOR_PRESETS["default"].mass * QUADROTOR_PRESETS["default"].gravity
SCENARIO = {
    "name": "controller_node_test",
    "area": {"size": [10.0, 10.0], "map_resolution": 0.1},
    "physics": {"dt": 0.001, "control_period": PERIOD_NS * 1e-9, "watchdog": 0.5},
    "teams": [{"agents": [{"type": "uav", "spawn": [2.0, 2.0, 0.0]}]}],
}


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """(scenario path, environment with a fresh gain cache); the cache is shared by this module's tests."""
    root = tmp_path_factory.mktemp("controller_node")
    scenario = root / "scenario.yaml"
    scenario.write_text(yaml.safe_dump(SCENARIO))
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", URTS_CACHE_DIR=str(root / "cache"))
    return scenario, env


def start_controller(scenario, env, domain_id, namespace=UAV, **params):
    """The node with ``params``; a status every period unless ``status_period`` is given (the tests read the
    status of given periods; test_the_status_comes_every_status_period_by_default holds the default)."""
    args = ["--ros-args", "-r", f"__ns:={namespace}", "-p", f"scenario_file:={scenario}", "-p", "use_sim_time:=true"]
    for key, value in {"status_period": 0.0, **params}.items():
        args += ["-p", f"{key}:={value}"]
    return subprocess.Popen(
        [sys.executable, "-m", "urts_control.node", *args],
        env=dict(env, ROS_DOMAIN_ID=str(domain_id)),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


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


def keyed_by_stamp(store: dict):
    """A subscription callback that keeps each message in ``store`` under its stamp (ns)."""
    return lambda m: store.__setitem__(stamp_ns(m.header.stamp), m)


class FakeSim(RosProbe):
    """Publishes the UAV's measurement stamped t_k and waits for the controller's command stamped t_k."""

    poll_s = 0.01  # wait_for_controller polls the graph, which wakes no spin

    def __init__(self, domain_id):
        super().__init__(domain_id, "fake_sim")
        qos = topics.qos_profiles()
        self.measurement_pub = self.node.create_publisher(Odometry, f"{UAV}/{topics.MEASUREMENT}", qos["lockstep"])
        self.reference_pub = self.node.create_publisher(
            MultiDOFJointTrajectory, f"{UAV}/{topics.REFERENCE}", qos["lockstep"]
        )
        self.commands, self.status, self.faults = {}, {}, {}
        self.command_sub = self.node.create_subscription(
            ActuatorCommand, f"{UAV}/{topics.COMMAND}", self._on_command, qos["lockstep"]
        )
        self.node.create_subscription(
            ControllerStatus, f"{UAV}/{topics.CONTROLLER_STATUS}", keyed_by_stamp(self.status), qos["sensor"]
        )
        self.node.create_subscription(
            FaultEstimate, f"{UAV}/{topics.FAULT_ESTIMATE}", keyed_by_stamp(self.faults), qos["sensor"]
        )

    def _on_command(self, msg):
        self.commands[stamp_ns(msg.header.stamp)] = (time.monotonic(), msg)

    def wait_for_controller(self, timeout):
        return self.spin_until(
            lambda: self.measurement_pub.get_subscription_count() > 0 and self.command_sub.get_publisher_count() > 0,
            timeout,
        )

    def exchange(self, k, position, velocity=(0.0, 0.0, 0.0)):
        """Publish measurement k; return (command effort by name, wall latency s) once answered."""
        t_ns = k * PERIOD_NS
        sent = time.monotonic()
        received, msg = self.send_until_answered(
            cv.make_odometry(
                cv.to_time(t_ns * 1e-9),
                position,
                (0.0, 0.0, 0.0, 1.0),
                velocity,
                (0.0, 0.0, 0.0),
                child_frame_id="team_1/uav/base_link",
            ),
            t_ns,
        )
        return dict(zip(msg.name, msg.effort)), received - sent

    def send_until_answered(self, msg, t_ns):
        """The command answering measurement ``msg`` (stamped ``t_ns``), which is sent again until answered, as
        the sim does for t_0: matched on this side does not mean matched on the controller's side yet, and a
        measurement sent before that is lost (seen on a fresh clone's first run, the controller just up)."""
        for _ in range(10):
            self.measurement_pub.publish(msg)
            if self.spin_until(lambda: t_ns in self.commands, 0.5):
                return self.commands[t_ns]
        raise AssertionError(f"no command for t_k = {t_ns} ns")

    def status_at(self, k, timeout=2.0):
        self.spin_until(lambda: k * PERIOD_NS in self.status, timeout)
        return self.status.get(k * PERIOD_NS)


def climb_reference(t0, position):
    """Hold ``position`` from t0 on (one point at rest): the node must track it."""
    return cv.make_uav_trajectory(
        cv.to_time(t0), [t0], [position], [0.0], [(0.0, 0.0, 0.0)], [0.0], [(0.0, 0.0, 0.0)], [0.0]
    )


def test_uav_node_answers_lockstep_holds_tracks_and_restarts_from_cache(setup):
    scenario, env = setup
    domain_id = free_domain_id()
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
    domain_id = free_domain_id()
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


def test_the_status_comes_every_status_period_by_default(setup):
    """controller_status and fault_estimate on the default status period's grid of t_k, the command every t_k."""
    scenario, env = setup
    domain_id = free_domain_id()
    proc = start_controller(scenario, env, domain_id, status_period=ControllerParams.status_period)
    sim = FakeSim(domain_id)
    try:
        assert sim.wait_for_controller(60), f"controller never showed up: {proc.poll()}"
        for k in range(25):
            sim.exchange(k, (2.0, 2.0, 1.0))
        sim.status_at(20)
        every = round(ControllerParams.status_period * 1e9 / PERIOD_NS)
        assert sorted(sim.commands) == [k * PERIOD_NS for k in range(25)]
        assert sorted(sim.status) == sorted(sim.faults) == [k * PERIOD_NS for k in range(0, 25, every)]
    finally:
        sim.close()
        stop(proc)


@pytest.mark.parametrize(
    "params, cause",
    [
        ({"sensor_faults": "[integral.x]"}, "Assumption 4.1 fails"),
        ({"rho": 0.01}, "rho = 0.01 is not achievable"),
        ({"mode": "robust"}, "mode must be one of"),
    ],
    ids=["unobservable", "infeasible", "bad-mode"],
)
def test_a_spec_that_cannot_work_exits_2_naming_the_cause(setup, params, cause):
    scenario, env = setup
    proc = start_controller(scenario, env, free_domain_id(), **params)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2, out
    assert "controller: error:" in out and cause in out, out


def test_an_agent_the_scenario_lacks_exits_2(setup):
    scenario, env = setup
    proc = start_controller(scenario, env, free_domain_id(), namespace="/team_2/uav")
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 2 and "has no agent '/team_2/uav'" in out, out


BIPED = "/team_1/biped_2"
SERVO_SCENARIO = dict(
    SCENARIO,
    name="controller_node_servo_test",
    teams=[{"agents": [{"type": "uav", "spawn": [2.0, 2.0, 0.0]}, {"type": "biped", "spawn": [4.0, 2.0, 0.0]}]}],
)  # control: servo by default


class FakeBipedSim(RosProbe):
    """Publishes a biped's joint measurement stamped t_k and waits for the command stamped t_k.

    With ``pelvis`` set (position, quaternion) and ``zmp`` (world xy), odom and contact of t_k go out before
    the joints, as the sim publishes them (the balance stabilizer needs them).
    """

    poll_s = FakeSim.poll_s

    def __init__(self, domain_id):
        super().__init__(domain_id, "fake_biped_sim")
        qos = topics.qos_profiles()
        self.measurement_pub = self.node.create_publisher(JointState, f"{BIPED}/{topics.MEASUREMENT}", qos["lockstep"])
        self.reference_pub = self.node.create_publisher(JointTrajectory, f"{BIPED}/{topics.REFERENCE}", qos["lockstep"])
        self.odom_pub = self.node.create_publisher(Odometry, f"{BIPED}/{topics.ODOM}", qos["lockstep"])
        self.contact_pub = self.node.create_publisher(ContactState, f"{BIPED}/{topics.CONTACT}", qos["lockstep"])
        self.pelvis, self.zmp = None, None
        self.commands, self.status, self.faults = {}, {}, []
        self.command_sub = self.node.create_subscription(
            ActuatorCommand, f"{BIPED}/{topics.COMMAND}", keyed_by_stamp(self.commands), qos["lockstep"]
        )
        self.node.create_subscription(
            ControllerStatus, f"{BIPED}/{topics.CONTROLLER_STATUS}", keyed_by_stamp(self.status), qos["sensor"]
        )
        self.node.create_subscription(
            FaultEstimate, f"{BIPED}/{topics.FAULT_ESTIMATE}", self.faults.append, qos["sensor"]
        )

    send_until_answered = FakeSim.send_until_answered
    status_at = FakeSim.status_at

    def wait_for_controller(self, timeout):
        return self.spin_until(
            lambda: (
                self.measurement_pub.get_subscription_count() > 0
                and self.command_sub.get_publisher_count() > 0
                and self.reference_pub.get_subscription_count() > 0
            ),
            timeout,
        )

    def exchange(self, k, q):
        """Publish measurement k with joint positions q; return the ActuatorCommand answering it."""
        t_ns = k * PERIOD_NS
        stamp = cv.to_time(t_ns * 1e-9)
        if self.pelvis is not None:
            self.publish_pelvis_and_contact(stamp)
        return self.send_until_answered(
            cv.make_joint_state(stamp, BIPED_JOINT_NAMES, position=q, velocity=np.zeros(12)), t_ns
        )

    def publish_pelvis_and_contact(self, stamp):
        self.odom_pub.publish(cv.make_odometry(stamp, self.pelvis[0], self.pelvis[1], np.zeros(3), np.zeros(3)))
        self.contact_pub.publish(
            ContactState(
                header=cv.make_header(stamp),
                zmp=cv.make_point([*self.zmp, 0.0]),
                zmp_valid=True,
                right_contact=True,
                right_normal_force=225.0,
            )
        )


def test_servo_biped_node_without_outer_loop_answers_with_the_reference_ahead_and_no_synthesis(setup, tmp_path):
    _, env = setup
    scenario = tmp_path / "servo.yaml"
    scenario.write_text(yaml.safe_dump(SERVO_SCENARIO))
    domain_id = free_domain_id()
    started = time.monotonic()
    proc = start_controller(scenario, env, domain_id, namespace=BIPED, servo_outer_loop="false", stabilizer="false")
    sim = FakeBipedSim(domain_id)
    try:
        assert sim.wait_for_controller(30), f"controller never showed up: {proc.poll()}"
        ready_s = time.monotonic() - started
        # No reference yet: the first measured posture is held, whatever is measured afterwards.
        first = np.linspace(-0.3, 0.6, 12)
        for k in range(5):
            msg = sim.exchange(k, first + 0.01 * k)
            assert list(msg.name) == list(BIPED_JOINT_NAMES) and list(msg.effort) == []
            np.testing.assert_allclose(msg.positions, first, atol=1e-12)
        status = sim.status_at(4)
        assert status is not None and status.mode == "servo" and status.missed_steps == 0
        assert status.tracking_error == pytest.approx(np.linalg.norm(0.04 * np.ones(12)), rel=1e-6)

        # A reference (joints listed in another order): targets q_r(t_k + T) sampled from it (the sim ramps the
        # servo target to the command over the period that starts at t_k); its points lie between periods.
        times = 0.055 + 0.02 * np.arange(4)
        rng = np.random.default_rng(3)
        q, qd, qdd = (rng.normal(scale=0.2, size=(4, 12)) for _ in range(3))
        order = list(reversed(range(12)))
        sim.reference_pub.publish(
            cv.make_joint_trajectory(
                cv.to_time(0.0), [BIPED_JOINT_NAMES[i] for i in order], times, q[:, order], qd[:, order], qdd[:, order]
            )
        )
        sim.spin_until(lambda: False, 0.3)  # let the reliable reference arrive before t_5
        for k in range(5, 14):
            msg = sim.exchange(k, first)
            want = sample_reference(times, q, qd, qdd, (k + 1) * PERIOD_NS * 1e-9)[0]
            np.testing.assert_allclose(msg.positions, want, atol=1e-9, err_msg=f"k = {k}")
        assert not np.allclose(sim.commands[13 * PERIOD_NS].positions, first)
        assert sim.status_at(13).mode == "servo"
        assert not sim.faults, "servo actuation has no observer: no fault_estimate"
    finally:
        sim.close()
        out = stop(proc)
    assert "biped servo actuation" in out and "synthesised" not in out and "from cache" not in out, out
    assert ready_s < 15.0, f"servo controller took {ready_s:.1f} s to come up"


def test_servo_biped_node_runs_the_ftc_as_the_servos_outer_loop_and_takes_up_a_sag(setup, tmp_path):
    """servo_outer_loop:=true: the H-infinity FTC corrects the servo targets. A joint that sags 0.02 rad below
    its target (a weak servo under load) gets a target raised until the measured joint meets the reference."""
    _, env = setup
    scenario = tmp_path / "servo.yaml"
    scenario.write_text(yaml.safe_dump(SERVO_SCENARIO))
    domain_id = free_domain_id()
    proc = start_controller(scenario, env, domain_id, namespace=BIPED, servo_outer_loop="true", stabilizer="false")
    sim = FakeBipedSim(domain_id)
    try:
        assert sim.wait_for_controller(90), f"controller never showed up: {proc.poll()}"
        posture = np.linspace(-0.3, 0.6, 12)
        sag = np.zeros(12)
        sag[3] = -0.02  # the left knee
        target = posture.copy()
        k = 0
        for k in range(300):  # 3 s: the measured joints are the last targets, from t_5 on plus the sag
            msg = sim.exchange(k, target + (sag if k >= 5 else 0.0))
            target = np.array(msg.positions)
        status = sim.status_at(k)
        assert status is not None and status.mode == "hold"  # no reference yet: the posture is the reference
        assert np.isfinite(status.attenuation_level) and status.verified_hinf_norm <= status.attenuation_level * 1.001
        np.testing.assert_allclose(target + sag, posture, atol=2e-3)  # the knee meets its posture
        assert target[3] - posture[3] > 0.015  # because its target was raised by about the sag
        np.testing.assert_allclose(np.delete(target, 3), np.delete(posture, 3), atol=2e-3)
        assert sim.faults, "the outer loop publishes its fault estimates"
    finally:
        sim.close()
        out = stop(proc)
    assert "outer loop of the joint servos" in out, out


def test_servo_biped_node_stabilizes_the_reference_from_odom_and_contact_of_the_same_stamp(setup, tmp_path):
    """The balance stabilizer (the default, here without the outer loop): t_k is answered only once the joints,
    odom and contact of t_k are all in; a robot that stands as its reference gets the reference; one whose
    pelvis pitches forward 0.02 rad over its stance foot gets its stance ankle pitched up (the toes pressed down)
    and its swing ankle pitched back (the swing sole levelled), nothing else."""
    from urts_motion.core.gait import RIGHT_STANCE
    from urts_motion.core.stabilizer import BodyModel, support_point
    from urts_motion.core.walking import WalkingModel, plan_walk

    _, env = setup
    scenario = tmp_path / "servo.yaml"
    scenario.write_text(yaml.safe_dump(SERVO_SCENARIO))
    model = WalkingModel()
    pattern = plan_walk(model, np.array([[0.0, 0.0], [0.6, 0.0]]))
    q_stance = pattern.q[int(np.nonzero(pattern.gait.support == RIGHT_STANCE)[0][10])]
    pelvis = np.array([4.0, 2.0, model.pelvis_height])
    sole = pelvis[:2] + support_point(BodyModel().state(q_stance), "right", model.robot)
    domain_id = free_domain_id()
    proc = start_controller(scenario, env, domain_id, namespace=BIPED, servo_outer_loop="false")
    sim = FakeBipedSim(domain_id)
    try:
        assert sim.wait_for_controller(30), f"controller never showed up: {proc.poll()}"
        assert sim.spin_until(
            lambda: sim.odom_pub.get_subscription_count() > 0 and sim.contact_pub.get_subscription_count() > 0, 10
        )
        sim.pelvis, sim.zmp = (pelvis, np.array([0.0, 0.0, 0.0, 1.0])), sole
        sim.exchange(0, q_stance)  # the held posture
        times = np.arange(0.0, 3.0, 0.05)
        sim.reference_pub.publish(
            cv.make_joint_trajectory(
                cv.to_time(0.0),
                BIPED_JOINT_NAMES,
                times,
                np.tile(q_stance, (len(times), 1)),
                np.zeros((len(times), 12)),
                np.zeros((len(times), 12)),
            )
        )
        sim.spin_until(lambda: False, 0.3)
        for k in range(1, 6):
            msg = sim.exchange(k, q_stance)
        np.testing.assert_allclose(msg.positions, q_stance, atol=1e-6)
        # the joints of t_6 alone are not answered: odom and contact of t_6 are missing
        sim.measurement_pub.publish(
            cv.make_joint_state(cv.to_time(0.06), BIPED_JOINT_NAMES, position=q_stance, velocity=np.zeros(12))
        )
        assert not sim.spin_until(lambda: 6 * PERIOD_NS in sim.commands, 0.5)
        sim.publish_pelvis_and_contact(cv.to_time(0.06))
        assert sim.spin_until(lambda: 6 * PERIOD_NS in sim.commands, 5.0)
        pitched = np.array([0.0, np.sin(0.01), 0.0, np.cos(0.01)])  # 0.02 rad forward
        sim.pelvis = (pelvis, pitched)
        for k in range(7, 20):
            msg = sim.exchange(k, q_stance)
        ankle, swing_ankle = BIPED_JOINT_NAMES.index("r_ankle_pitch"), BIPED_JOINT_NAMES.index("l_ankle_pitch")
        assert msg.positions[ankle] - q_stance[ankle] > 1e-3
        # the swing sole turned toward level: pitched back (integrating, since these joints never follow it)
        assert msg.positions[swing_ankle] - q_stance[swing_ankle] < -0.01
        moved = [ankle, swing_ankle]
        np.testing.assert_allclose(np.delete(msg.positions, moved), np.delete(q_stance, moved), atol=2e-3)
        assert sim.status_at(19).missed_steps == 1  # t_6, answered after the scenario's 0.5 s watchdog
    finally:
        sim.close()
        out = stop(proc)
    assert "through the balance stabilizer" in out, out


def test_a_servo_biped_pushed_near_a_landing_asks_for_a_step_and_answers_no_later_period_before_the_reply(
    setup, tmp_path
):
    """Step adjustment's exchange (core.landing_exchange): a robot rolled 0.2 rad toward its swing foot 0.12 s
    before the landing of a walking reference sends one StepAdjustment (the move sideways, toward the roll) and
    answers the next period only once the motion planner's reply has come; the moved window in the reply is what
    it then tracks."""
    from urts_interfaces.msg import StepAdjustment, StepAdjustmentResult
    from urts_motion.core.walking import WalkingModel, plan_walk

    _, env = setup
    scenario = tmp_path / "servo.yaml"
    scenario.write_text(yaml.safe_dump(SERVO_SCENARIO))
    model = WalkingModel()
    pattern = plan_walk(model, np.array([[0.0, 0.0], [1.2, 0.0]]))
    step = pattern.timeline.steps[5]
    keep = (pattern.t >= step.t_land - 0.2) & (pattern.t <= step.t_land + 0.6)
    times = pattern.t[keep] - (step.t_land - 0.2)  # the landing at 0.2 s
    q_ref = pattern.q[keep]
    stance_right = step.swing_to.side == "left"
    roll = -0.2 if stance_right else 0.2  # a positive roll tips the body to its right
    half = 0.5 * roll
    domain_id = free_domain_id()
    proc = start_controller(scenario, env, domain_id, namespace=BIPED, servo_outer_loop="false")
    sim = FakeBipedSim(domain_id)
    qos = topics.qos_profiles()["lockstep"]
    requests = []
    sim.node.create_subscription(StepAdjustment, f"{BIPED}/{topics.STEP_ADJUSTMENT_REQUEST}", requests.append, qos)
    reply_pub = sim.node.create_publisher(StepAdjustmentResult, f"{BIPED}/{topics.STEP_ADJUSTMENT_RESULT}", qos)
    try:
        assert sim.wait_for_controller(30), f"controller never showed up: {proc.poll()}"
        assert sim.spin_until(
            lambda: sim.odom_pub.get_subscription_count() > 0 and reply_pub.get_subscription_count() > 0, 10
        )
        sim.pelvis = (np.array([4.0, 2.0, model.pelvis_height]), np.array([np.sin(half), 0.0, 0.0, np.cos(half)]))
        sim.zmp = np.array([4.0, 2.0])
        sim.reference_pub.publish(
            cv.make_joint_trajectory(
                cv.to_time(0.0), BIPED_JOINT_NAMES, times, q_ref, np.zeros_like(q_ref), np.zeros_like(q_ref)
            )
        )
        sim.spin_until(lambda: False, 0.3)
        k = 0
        while not requests and k < 15:
            sim.exchange(k, q_ref[np.searchsorted(times, k * 0.01)])
            sim.spin_until(lambda: bool(requests), 0.3)  # it follows the command
            k += 1
        assert len(requests) == 1, "no step adjustment request"
        request = requests[0]
        t_d = cv.seconds(request.header.stamp)
        assert t_d == pytest.approx((k - 1) * 0.01) and 0.2 - 0.12 - 1e-9 <= t_d < 0.2
        assert request.takes_over == pytest.approx(t_d + 0.01) and request.landing_time <= 0.2 + 1e-9
        move = cv.vector3_to_array(request.move)
        assert np.sign(move[1]) == -np.sign(roll) and abs(move[1]) > 0.01  # toward where the body rolls
        # the next period is not answered before the reply, and at once after it
        stamp = cv.to_time(k * 0.01)
        sim.publish_pelvis_and_contact(stamp)
        sim.measurement_pub.publish(
            cv.make_joint_state(stamp, BIPED_JOINT_NAMES, position=q_ref[k], velocity=np.zeros(12))
        )
        assert not sim.spin_until(lambda: k * PERIOD_NS in sim.commands, 1.0)
        moved_q = q_ref.copy()
        moved_q[:, 0] += 0.05  # a recognisable "moved" reference: the left hip yaw turned
        after = times >= request.takes_over - 1e-9
        window = cv.make_joint_trajectory(
            cv.to_time(request.takes_over), BIPED_JOINT_NAMES, times[after], moved_q[after], None, None
        )
        reply_pub.publish(cv.make_step_adjustment_result(request.header.stamp, move, "", window))
        assert sim.spin_until(lambda: k * PERIOD_NS in sim.commands, 5.0), "not answered after the reply"
        command = sim.exchange(k + 1, q_ref[k + 1])
        assert command.positions[0] == pytest.approx(q_ref[k + 2, 0] + 0.05, abs=0.02)  # tracks the moved window
    finally:
        sim.close()
        stop(proc)


def test_servo_biped_node_in_reference_lockstep_answers_t_k_only_once_the_reference_reaches_t_k_plus_t(setup, tmp_path):
    """reference_lockstep:=true: no answer to t_k (at start-up included) until the latest reference reaches
    t_k + T; the reference that arrives then is answered at once, and the targets are sampled from it."""
    _, env = setup
    scenario = tmp_path / "servo.yaml"
    scenario.write_text(yaml.safe_dump(SERVO_SCENARIO))
    domain_id = free_domain_id()
    proc = start_controller(
        scenario,
        env,
        domain_id,
        namespace=BIPED,
        servo_outer_loop="false",
        stabilizer="false",
        reference_lockstep="true",
    )
    sim = FakeBipedSim(domain_id)
    posture = np.linspace(-0.3, 0.6, 12)
    try:
        assert sim.wait_for_controller(30), f"controller never showed up: {proc.poll()}"
        sim.spin_until(lambda: False, 0.5)  # matched both ways
        measurement = cv.make_joint_state(cv.to_time(0.0), BIPED_JOINT_NAMES, position=posture, velocity=np.zeros(12))
        sim.measurement_pub.publish(measurement)
        assert not sim.spin_until(lambda: 0 in sim.commands, 1.0), "answered t_0 without a reference"

        def window(t0, t1, value):
            times = np.arange(t0, t1 + 1e-9, 0.005)
            q = np.tile(posture + value, (len(times), 1))
            return cv.make_joint_trajectory(cv.to_time(t0), BIPED_JOINT_NAMES, times, q, 0 * q, 0 * q)

        sim.reference_pub.publish(window(0.0, 0.005, 0.1))  # short of t_0 + T
        assert not sim.spin_until(lambda: 0 in sim.commands, 1.0), "answered t_0 with a reference short of t_0 + T"
        sim.reference_pub.publish(window(0.0, 0.03, 0.2))
        assert sim.spin_until(lambda: 0 in sim.commands, 5.0), "no answer once the reference reached t_0 + T"
        np.testing.assert_allclose(sim.commands[0].positions, posture + 0.2, atol=1e-9)
        for k in (1, 2):
            np.testing.assert_allclose(sim.exchange(k, posture).positions, posture + 0.2, atol=1e-9)
        sim.measurement_pub.publish(
            cv.make_joint_state(cv.to_time(0.03), BIPED_JOINT_NAMES, position=posture, velocity=np.zeros(12))
        )
        assert not sim.spin_until(lambda: 3 * PERIOD_NS in sim.commands, 1.0), "answered past the reference's end"
    finally:
        sim.close()
        stop(proc)
