"""sim_bridge: the rclpy shell around core.world.SarWorld, in lockstep with the controllers.

Owns /clock. Each control period k it publishes, stamped t_k:
/clock, per agent ``measurement`` (faulted) and ``odom`` (ground truth), per
biped ``contact``, and /detections when a victim is seen for the first time;
/map once (transient-local) and /diagnostics about once a wall second.
Every ``COVERAGE_OBSERVE_PERIOD_S`` of sim time each agent's sensor footprint
is added to the area seen (core.seen_area), published on /coverage
(transient-local) every ``COVERAGE_PUBLISH_PERIOD_S``. For viewers (RViz,
Foxglove): per agent ``robot_description`` (latched URDF), /tf_static
(map -> <ns>/odom, the identity: the sim's poses are ground truth;
<ns>/base_link -> the URDF's root link) and, every ``TF_PERIOD_S``, /tf
(<ns>/odom -> <ns>/base_link, and each biped link in its root link's frame).

Lockstep (``lockstep: true``): physics steps only once every agent's
``command`` stamped t_k has arrived, or when the wall-clock watchdog of the
scenario expires; then the late agents' last commands are held and each
miss is counted (core.lockstep). The first period waits up to
``startup_timeout`` for every controller (they synthesise gains at start-up),
re-publishing t_0 so that a controller that joins late still gets it. Later
in the run, a node that subscribes to an agent's ``measurement`` or ``odom``
(a controller or motion planner the launcher has respawned) gets the period
in progress published again every half second while that agent's answer is
missing, until it answers, instead of at the next period after the watchdog.
Until then each period waits the watchdog and holds that agent's last command
(counted as misses): with the scenario's watchdog of seconds, the world all
but waits for a controller or motion planner that is being started again.
``paused: true`` (a dynamic parameter, like Gazebo's pause) holds the world
before its next physics step, t_k published and answered, until it is set
false (``ros2 param set /sim_bridge paused false``): a test or a user
connects every node, then lets time run.
An agent the scenario disables (``target: agent, kind: disable``) is out of
the run from the first period at or after the fault's start: its odom,
measurement and contact are no longer published (its /tf goes on, so a viewer
shows the body fall), no period waits for its command, and the world ignores
its commands (core.world). Its behaviour layer notices the silence and
reports the agent lost (docs/behavior.md).
``lockstep: false`` free-runs with the
commands held as they arrive (zero until a first one; a servo-actuated biped
holds its spawn posture), for runs without controllers.

A command is ActuatorCommand ``effort`` for every UAV and torque-actuated
biped, ``positions`` (joint targets) for a servo-actuated biped (scenario
``control.biped_actuation``); one without the field its agent needs is
ignored with a warning, the last command then held.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import OccupancyGrid, Odometry
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from urts_common import conversions, topics
from urts_common.node_main import run_node
from urts_common.rejections import InputRejections
from urts_common.scenario import default_scenario_path, load_scenario
from urts_interfaces.msg import ActuatorCommand, ContactState, TargetDetectionArray
from urts_sim_bridge import conversions as sim_messages
from urts_sim_bridge.core.links import DegradedLink
from urts_sim_bridge.core.lockstep import Lockstep
from urts_sim_bridge.core.world import SarWorld

DIAGNOSTICS_PERIOD_S = 1.0
#: Free-running, commands and housekeeping (parameters, own clock) are served at most this often
#: (wall s): an executor pass costs as much as publishing a whole period.
FREE_RUN_SPIN_PERIOD_S = 0.005
_CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
#: While waiting for the first commands, t_0 is published again this often (wall s); so is a later period while it
#: waits for an agent whose lockstep streams got a new subscriber (a respawned controller or motion planner).
REPUBLISH_PERIOD_S = 0.5
#: Sim s between footprint observations for /coverage (a UAV at 3 m/s moves 0.75 m of its 5.8 m wide footprint)
COVERAGE_OBSERVE_PERIOD_S = 0.25
#: Sim s between /coverage grids (40 kB for the default 20 m x 20 m map at 0.1 m)
COVERAGE_PUBLISH_PERIOD_S = 1.0
#: Sim s between /tf messages (50 Hz: a viewer interpolates; every period would double the recording)
TF_PERIOD_S = 0.02


def _stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class SimBridge(Node):
    def __init__(self):
        super().__init__("sim_bridge")
        scenario_file = (
            self.declare_parameter(
                "scenario_file",
                "",
                ParameterDescriptor(
                    description="Scenario YAML to simulate; empty = the built-in default", read_only=True
                ),
            ).value
            or default_scenario_path()
        )
        self.lockstep_enabled = bool(
            self.declare_parameter(
                "lockstep",
                False,
                ParameterDescriptor(
                    description="Wait each control period for every agent's command (true) or free-run with held "
                    "commands (false)",
                    read_only=True,
                ),
            ).value
        )
        startup_timeout = float(
            self.declare_parameter(
                "startup_timeout",
                300.0,
                ParameterDescriptor(
                    description="Wall s the first period (t_0) waits for every controller's first command before the "
                    "watchdog applies",
                    read_only=True,
                ),
            ).value
        )
        self.paused = bool(
            self.declare_parameter(
                "paused",
                False,
                ParameterDescriptor(description="Hold the world before its next physics step while true"),
            ).value
        )
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.scenario = load_scenario(scenario_file)
        self.world = SarWorld(self.scenario)
        physics = self.scenario.physics
        self.period_ns = int(round(physics.control_period * 1e9))
        self.lockstep = Lockstep(
            list(self.world.agents), self.period_ns, physics.watchdog_s, max(startup_timeout, physics.watchdog_s)
        )

        qos = topics.qos_profiles()
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK, _CLOCK_QOS)
        self.map_pub = self.create_publisher(OccupancyGrid, topics.MAP, qos["map"])
        self.coverage_pub = self.create_publisher(OccupancyGrid, topics.COVERAGE, qos["map"])
        self.tf_pub = self.create_publisher(TFMessage, topics.TF, qos["tf"])
        self.tf_static_pub = self.create_publisher(TFMessage, topics.TF_STATIC, qos["tf_static"])
        self.tf_steps = self._steps(TF_PERIOD_S)
        self.description_pubs = {
            ns: self.create_publisher(String, f"{ns}/{topics.ROBOT_DESCRIPTION}", qos["latched"])
            for ns in self.world.agents
        }
        self.coverage_observe_steps = self._steps(COVERAGE_OBSERVE_PERIOD_S)
        self.coverage_publish_steps = self._steps(COVERAGE_PUBLISH_PERIOD_S)
        self.detections_pub = self.create_publisher(TargetDetectionArray, topics.DETECTIONS, qos["detections"])
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos["events"])
        self.odom_pubs, self.throttled_odom_pubs, self.measurement_pubs, self.contact_pubs = {}, {}, {}, {}
        self.throttled_odom_steps = self._steps(topics.ODOM_THROTTLED_PERIOD_S)
        #: The best-effort stream of each agent, through the scenario's links (lossless by default).
        self.links = {
            ns: DegradedLink(self.scenario.links, self.scenario.seed, stream)
            for stream, ns in enumerate(self.world.agents)
        }
        #: Agents whose lockstep streams got a new subscriber and which have not answered a period since.
        self.rejoining = set()
        for ns, agent in self.world.agents.items():
            # odom and contact are reliable (best-effort readers still match): a biped controller's balance
            # stabilizer answers t_k only once it has both of t_k
            self.odom_pubs[ns] = self.create_publisher(
                Odometry, f"{ns}/{topics.ODOM}", qos["lockstep"], event_callbacks=self._watch_joins(ns)
            )
            self.throttled_odom_pubs[ns] = self.create_publisher(
                Odometry, f"{ns}/{topics.ODOM_THROTTLED}", qos["sensor"]
            )
            kind = Odometry if agent.is_uav else JointState
            self.measurement_pubs[ns] = self.create_publisher(
                kind, f"{ns}/{topics.MEASUREMENT}", qos["lockstep"], event_callbacks=self._watch_joins(ns)
            )
            if not agent.is_uav:
                self.contact_pubs[ns] = self.create_publisher(ContactState, f"{ns}/{topics.CONTACT}", qos["lockstep"])
            self.create_subscription(
                ActuatorCommand, f"{ns}/{topics.COMMAND}", lambda msg, ns=ns: self._on_command(ns, msg), qos["lockstep"]
            )
        self.create_subscription(String, topics.RESTARTING, self._on_restarting, qos["events"])
        self.rejections = InputRejections(self)
        self._diag_wall = time.monotonic()
        self._diag_sim = 0.0
        self.get_logger().info(
            f"scenario {self.scenario.name!r} ({scenario_file}): {len(self.world.agents)} agents, "
            f"dt {physics.dt * 1e3:g} ms, control period {physics.control_period * 1e3:g} ms, "
            + (
                f"lockstep, watchdog {physics.watchdog_s:g} s"
                if self.lockstep_enabled
                else "free-running (no lockstep)"
            )
        )

    def _steps(self, seconds: float) -> int:
        """Control periods in ``seconds`` of sim time (at least one)."""
        return max(1, round(seconds * 1e9 / self.period_ns))

    def _watch_joins(self, ns: str) -> PublisherEventCallbacks:
        def matched(status) -> None:
            if status.current_count_change > 0:
                self.rejoining.add(ns)
                self.lockstep.rejoined(ns)

        return PublisherEventCallbacks(matched=matched)

    def _on_restarting(self, msg: String) -> None:
        if msg.data in self.world.agents and not self.world.disabled(msg.data):
            self.lockstep.restart(msg.data)
            self.rejoining.add(msg.data)
            self.get_logger().info(
                f"{msg.data} is starting a node again: periods wait up to {self.lockstep.startup_timeout_s:g} s "
                f"for it until it answers"
            )

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == "paused":
                if parameter.type_ != Parameter.Type.BOOL:
                    return SetParametersResult(successful=False, reason="paused is a bool")
                self.paused = parameter.value
        return SetParametersResult(successful=True)

    # ---------------------------------------------------------- commands

    def _on_command(self, ns: str, msg: ActuatorCommand) -> None:
        agent = self.world.agents[ns]
        topic = f"{ns}/{topics.COMMAND}"
        try:
            # a servo-actuated biped takes joint position targets, every other agent efforts (docs/sim.md)
            command = conversions.command_to_array(msg, agent.command_names, agent.command_field)
        except conversions.InvalidMessage as exc:
            self.rejections.reject(topic, str(exc))
            return
        # stale (or early): t_k has already been closed by the watchdog
        current = not self.lockstep_enabled or self.lockstep.answer(
            ns, conversions.stamp_ns(msg.header.stamp), time.monotonic()
        )
        if not np.all(np.isfinite(command)):
            # A diverged controller must not put NaN into the physics (it poisons every body in the world); the
            # answer still counts, so the lockstep goes on with the last command held.
            self.rejections.reject(topic, f"{command.tolist()} is not finite: the last command is held")
        elif current:
            self.world.set_command(ns, command)

    # ---------------------------------------------------------- publishing

    def _publish_period(self, stamp_ns: int) -> None:
        """Everything the world shows at t_k."""
        stamp = _stamp(stamp_ns)
        world = self.world
        self.clock_pub.publish(Clock(clock=stamp))
        for ns, agent in world.agents.items():
            if world.disabled(ns):
                continue
            s = world.odom(ns)
            base = topics.base_frame(ns)
            odom = conversions.make_odometry(
                stamp, s.position, s.orientation, s.linear_velocity, s.angular_velocity, child_frame_id=base
            )
            self.odom_pubs[ns].publish(odom)
            if world.step_index % self.throttled_odom_steps == 0:
                self.links[ns].send(stamp_ns * 1e-9, odom)
            for held in self.links[ns].due(stamp_ns * 1e-9):
                self.throttled_odom_pubs[ns].publish(held)
            y = world.measured(ns)
            if agent.is_uav:
                msg = conversions.make_odometry(
                    stamp, y.position, y.orientation, y.velocity, y.angular_velocity, child_frame_id=base
                )
            else:
                msg = conversions.make_joint_state(stamp, agent.command_names, position=y.position, velocity=y.velocity)
            self.measurement_pubs[ns].publish(msg)
            if not agent.is_uav:
                self.contact_pubs[ns].publish(sim_messages.contact_state(stamp, world.contact(ns)))
        found = world.detect()
        if found:
            self.detections_pub.publish(sim_messages.detections(stamp, found))
            for d in found:
                self.get_logger().info(
                    f"{d.agent} found {d.victim_id} at ({d.position[0]:.1f}, {d.position[1]:.1f}), {d.range:.1f} m"
                )

    def publish_map(self) -> None:
        grid = self.world.occupancy_grid()
        self.map_pub.publish(conversions.make_occupancy_grid(_stamp(0), grid.data, grid.resolution, grid.origin))

    def publish_robots(self) -> None:
        """Once: each agent's URDF and its static frames."""
        stamp, static = _stamp(0), []
        for ns in self.world.agents:
            self.description_pubs[ns].publish(String(data=self.world.robot_description(ns)))
            static.append(
                conversions.make_transform_stamped(stamp, topics.MAP_FRAME, topics.odom_frame(ns), np.zeros(3))
            )
            root = self.world.root_link(ns)
            if topics.agent_frame(ns, root) != topics.base_frame(ns):
                static.append(
                    conversions.make_transform_stamped(
                        stamp, topics.base_frame(ns), topics.agent_frame(ns, root), np.zeros(3)
                    )
                )
        self.tf_static_pub.publish(TFMessage(transforms=static))

    def _publish_tf(self, stamp_ns: int) -> None:
        if self.world.step_index % self.tf_steps:
            return
        stamp, transforms = _stamp(stamp_ns), []
        for ns in self.world.agents:
            s = self.world.odom(ns)
            transforms.append(
                conversions.make_transform_stamped(
                    stamp, topics.odom_frame(ns), topics.base_frame(ns), s.position, s.orientation
                )
            )
            root = topics.agent_frame(ns, self.world.root_link(ns))
            transforms += [
                conversions.make_transform_stamped(stamp, root, topics.agent_frame(ns, link), position, orientation)
                for link, position, orientation in self.world.link_poses(ns)
            ]
        self.tf_pub.publish(TFMessage(transforms=transforms))

    def _observe_coverage(self) -> None:
        """Add the footprints of t_k to the area seen; publish it every COVERAGE_PUBLISH_PERIOD_S."""
        k = self.world.step_index
        if k % self.coverage_observe_steps:
            return
        seen = self.world.observe_area()
        if k % self.coverage_publish_steps == 0:
            grid = seen.grid
            self.coverage_pub.publish(
                conversions.make_occupancy_grid(
                    _stamp(k * self.period_ns), seen.grid_values(), grid.resolution, grid.origin
                )
            )

    def _maybe_publish_diagnostics(self, wall_now: float) -> None:
        elapsed = wall_now - self._diag_wall
        if elapsed < DIAGNOSTICS_PERIOD_S:
            return
        sim_now = self.world.time
        rtf = (sim_now - self._diag_sim) / elapsed
        self._diag_wall, self._diag_sim = wall_now, sim_now
        self.diagnostics_pub.publish(
            sim_messages.lockstep_status(
                _stamp(self.world.step_index * self.period_ns),
                sim_now,
                self.world.step_index,
                rtf,
                self.lockstep_enabled,
                self.lockstep,
                self.links.values(),
            )
        )

    # ---------------------------------------------------------- main loop

    def run(self, executor: SingleThreadedExecutor) -> None:
        """Publish t_k, wait for the answers (or the watchdog), step, repeat."""
        self.publish_map()
        self.publish_robots()
        last_spin = 0.0
        while rclpy.ok(context=self.context):
            stamp_ns = self.world.step_index * self.period_ns
            self._retire_disabled(stamp_ns)
            self._publish_period(stamp_ns)
            self._observe_coverage()
            self._publish_tf(stamp_ns)
            if self.lockstep_enabled:
                self.lockstep.open(time.monotonic())
                last_publish = time.monotonic()
                while not self.lockstep.ready(time.monotonic()) and rclpy.ok(context=self.context):
                    executor.spin_once(timeout_sec=0.01)
                    self._maybe_publish_diagnostics(time.monotonic())
                    waiting = (
                        self.lockstep.missing()
                        if self.lockstep.starting
                        else sorted(self.rejoining.intersection(self.lockstep.missing()))
                    )
                    if waiting and time.monotonic() - last_publish >= REPUBLISH_PERIOD_S:
                        # a node that has just subscribed, or one whose first answer needs another node's reply to
                        # this period (a biped controller's reference), gets it again until the agent answers
                        self._publish_period(stamp_ns)
                        last_publish = time.monotonic()
                        self.get_logger().info(
                            f"t = {stamp_ns * 1e-9:.3f} s published again, waiting for the "
                            f"{'first ' if self.lockstep.starting else ''}command from "
                            f"{', '.join(waiting)}",
                            throttle_duration_sec=10.0,
                        )
                missed = self.lockstep.advance()
                self.rejoining.intersection_update(missed)  # an answer ends the rejoin (t_0's: the start-up's)
                if missed:
                    self.get_logger().warn(
                        f"t = {stamp_ns * 1e-9:.3f} s: no command from {', '.join(missed)}; holding the last one",
                        throttle_duration_sec=5.0,
                    )
            elif time.monotonic() - last_spin >= FREE_RUN_SPIN_PERIOD_S:
                executor.spin_once(timeout_sec=0.0)
                last_spin = time.monotonic()
            while self.paused and rclpy.ok(context=self.context):
                executor.spin_once(timeout_sec=0.05)
                self._maybe_publish_diagnostics(time.monotonic())
            self.world.step()
            self._maybe_publish_diagnostics(time.monotonic())

    def _retire_disabled(self, stamp_ns: int) -> None:
        """Agents disabled from t_k on leave the lockstep (and say so once)."""
        for ns in self.lockstep.awaited:
            if self.world.disabled(ns):
                self.lockstep.retire(ns)
                self.rejoining.discard(ns)
                self.get_logger().warn(
                    f"t = {stamp_ns * 1e-9:.3f} s: {ns} disabled (scenario fault): motors off, "
                    f"no more sensor streams, no period waits for it"
                )

    def destroy_node(self):
        self.world.close()
        return super().destroy_node()


def _spin_in_lockstep(node: SimBridge) -> None:
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        node.run(executor)
    finally:
        executor.remove_node(node)


def main(args=None) -> int:
    return run_node(SimBridge, "sim_bridge", args, spin=_spin_in_lockstep)


if __name__ == "__main__":
    sys.exit(main())
