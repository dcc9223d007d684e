"""sim_bridge: the rclpy shell around core.world.SarWorld, in lockstep with the controllers.

Owns /clock, published every ``CLOCK_PERIOD_S`` of sim time (core.cadence). Each control period k it publishes,
stamped t_k: per agent ``measurement`` (faulted) and
``odom`` (ground truth), per biped ``contact``, and /detections when a victim is seen for the first time; /map once
(transient-local) and /diagnostics about once a wall second. Every ``COVERAGE_OBSERVE_PERIOD_S`` of sim time
(core.cadence) each agent's sensor footprint is added to the area seen (core.seen_area), published on /coverage
(transient-local) every ``COVERAGE_PUBLISH_PERIOD_S``. For viewers (RViz, Foxglove): per agent
``robot_description`` (latched URDF), /tf_static (map -> <ns>/odom, the identity: the sim's poses are ground truth;
<ns>/base_link -> the URDF's root link) and, every ``TF_PERIOD_S``, /tf (<ns>/odom -> <ns>/base_link, and each
biped link in its root link's frame).

Lockstep (``lockstep: true``): physics steps only once every agent's ``command`` stamped t_k has arrived, or when
the scenario's wall-clock watchdog expires; the late agents' last commands are then held and each miss counted.
The first period waits up to ``startup_timeout`` for every controller (they synthesise gains at start-up), and so
does each period an agent is missing from after the launcher's /restarting notice for it, until it answers. While
an agent is missing, t_0, or a later period once a new node has subscribed to the agent's ``measurement`` or
``odom`` (a respawned controller or motion planner), is published again every half second (core.lockstep).
``paused: true`` (a dynamic parameter, like Gazebo's pause) holds the world before its next physics step, t_k
published and answered, until it is set false (``ros2 param set /sim_bridge paused false``): a test or a user
connects every node, then lets time run. An agent the scenario disables (``target: agent, kind: disable``) is out
of the run from the first period at or after the fault's start: its odom, measurement and contact are no longer
published (its /tf goes on, so a viewer shows the body fall), no period waits for its command, and the world
ignores its commands (core.world); its behaviour layer reports it lost (docs/behavior.md). ``lockstep: false``
free-runs with the commands held as they arrive (zero until a first one; a servo-actuated biped holds its spawn
posture), for runs without controllers.

A command is ActuatorCommand ``effort`` for every UAV and torque-actuated biped, ``positions`` (joint targets) for
a servo-actuated biped (scenario ``control.biped_actuation``); one without the field its agent needs is ignored
with a warning, the last command then held.

The publishers are urts_sim_bridge.streams's; the lockstep's policy is core.lockstep's, the streams' cadence
core.cadence's.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.parameter import Parameter
from std_msgs.msg import String

from urts_common import conversions, topics
from urts_common.lean_executor import LeanExecutor
from urts_common.lean_node import LeanNode
from urts_common.node_main import clock_driver, run_node
from urts_common.parameters import declare_dataclass
from urts_common.rejections import InputRejections
from urts_common.scenario import default_scenario_path, load_scenario
from urts_interfaces.msg import ActuatorCommand
from urts_sim_bridge.core.cadence import FREE_RUN_SPIN_PERIOD_S, RealTimeFactor, Schedule, Throttle
from urts_sim_bridge.core.config import BridgeConfig
from urts_sim_bridge.core.links import DegradedLink
from urts_sim_bridge.core.lockstep import Lockstep
from urts_sim_bridge.core.world import SarWorld
from urts_sim_bridge.streams import WorldStreams


class SimBridge(LeanNode):
    def __init__(self, **node_kwargs):
        super().__init__("sim_bridge", **node_kwargs)
        config = declare_dataclass(self, BridgeConfig)
        scenario_file = config.scenario_file or default_scenario_path()
        self.lockstep_enabled = config.lockstep
        self.paused = config.paused
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.scenario = load_scenario(scenario_file)
        self.world = SarWorld(self.scenario)
        physics = self.scenario.physics
        self.lockstep = Lockstep.for_physics(self.world.agents, physics, config.startup_timeout)
        self.schedule = Schedule(self.lockstep.control_period_ns, topics.ODOM_THROTTLED_PERIOD_S)
        #: The best-effort stream of each agent, through the scenario's links (lossless by default).
        links = {
            ns: DegradedLink(self.scenario.links, self.scenario.seed, stream)
            for stream, ns in enumerate(self.world.agents)
        }
        self.streams = WorldStreams(self, self.world, links, self._watch_joins)
        qos = topics.qos_profiles()
        for ns in self.world.agents:
            self.create_subscription(
                ActuatorCommand, f"{ns}/{topics.COMMAND}", lambda msg, ns=ns: self._on_command(ns, msg), qos["lockstep"]
            )
        self.create_subscription(String, topics.RESTARTING, self._on_restarting, qos["events"])
        self.rejections = InputRejections(self)
        self.rtf = RealTimeFactor(time.monotonic())
        self.set_sim_time = clock_driver(self)
        self.get_logger().info(
            f"scenario {self.scenario.name!r} ({scenario_file}): {len(self.world.agents)} agents, "
            f"dt {physics.dt * 1e3:g} ms, control period {physics.control_period * 1e3:g} ms, "
            + (
                f"lockstep, watchdog {physics.watchdog_s:g} s"
                if self.lockstep_enabled
                else "free-running (no lockstep)"
            )
        )

    def _watch_joins(self, ns: str) -> PublisherEventCallbacks:
        def matched(status) -> None:
            if status.current_count_change > 0:
                self.lockstep.rejoined(ns)

        return PublisherEventCallbacks(matched=matched, use_default_callbacks=False)

    def _on_restarting(self, msg: String) -> None:
        if msg.data in self.world.agents and not self.world.disabled(msg.data):
            self.lockstep.restart(msg.data)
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

    def _publish_period(self, stamp_ns: int, again: bool = False) -> None:
        """Everything the world shows at t_k; ``again``: t_k once more, its /clock and planning odometry too, for
        the nodes that start (a motion planner that starts between two grid points plans from t_k's)."""
        k = self.world.step_index
        grid = self.schedule.throttled_odom(k)
        found = self.streams.period(stamp_ns, again or self.schedule.clock(k), grid, again or grid)
        for d in found:
            self.get_logger().info(
                f"{d.agent} found {d.victim_id} at ({d.position[0]:.1f}, {d.position[1]:.1f}), {d.range:.1f} m"
            )

    def _maybe_publish_diagnostics(self, wall_now: float) -> None:
        rtf = self.rtf.read(wall_now, self.world.time)
        if rtf is not None:
            stamp_ns = self.schedule.stamp_ns(self.world.step_index)
            self.streams.status(stamp_ns, rtf, self.lockstep_enabled, self.lockstep)

    # ---------------------------------------------------------- main loop

    def run(self, executor: LeanExecutor) -> None:
        """Publish t_k, wait for the answers (or the watchdog), step, repeat."""
        self.streams.fixed()
        free_run_spin = Throttle(FREE_RUN_SPIN_PERIOD_S)
        while rclpy.ok(context=self.context):
            k = self.world.step_index
            stamp_ns = self.schedule.stamp_ns(k)
            if self.set_sim_time is not None:
                self.set_sim_time(stamp_ns)
            self._retire_disabled(stamp_ns)
            self._publish_period(stamp_ns)
            if self.schedule.observe_coverage(k):
                # the footprints of t_k are added to the area seen whether or not it is published now
                seen = self.world.observe_area()
                if self.schedule.publish_coverage(k):
                    self.streams.area_seen(stamp_ns, seen)
            if self.schedule.tf(k):
                self.streams.frames(stamp_ns)
            if self.lockstep_enabled:
                self._wait_for_answers(executor, stamp_ns)
            elif free_run_spin.due(time.monotonic()):
                executor.spin_once(timeout_sec=0.0)
                free_run_spin.mark(time.monotonic())
            while self.paused and rclpy.ok(context=self.context):
                executor.spin_once(timeout_sec=0.05)
                self._maybe_publish_diagnostics(time.monotonic())
            self.world.step()
            self._maybe_publish_diagnostics(time.monotonic())

    def _wait_for_answers(self, executor: LeanExecutor, stamp_ns: int) -> None:
        """Serve the commands until period t_k may step (core.lockstep), publishing it again when due."""
        lockstep = self.lockstep
        lockstep.open(time.monotonic())
        while not lockstep.ready(time.monotonic()) and rclpy.ok(context=self.context):
            executor.spin_once(timeout_sec=0.01)
            self._maybe_publish_diagnostics(time.monotonic())
            waiting = lockstep.republish_due(time.monotonic())
            if waiting:
                # a node that has just subscribed, or one whose first answer needs another node's reply to this
                # period (a biped controller's reference), gets it again until the agent answers
                self._publish_period(stamp_ns, again=True)
                lockstep.published(time.monotonic())
                self.get_logger().info(
                    f"t = {stamp_ns * 1e-9:.3f} s published again, waiting for the "
                    f"{'first ' if lockstep.starting else ''}command from {', '.join(waiting)}",
                    throttle_duration_sec=10.0,
                )
        missed = lockstep.advance()
        if missed:
            self.get_logger().warn(
                f"t = {stamp_ns * 1e-9:.3f} s: no command from {', '.join(missed)}; holding the last one",
                throttle_duration_sec=5.0,
            )

    def _retire_disabled(self, stamp_ns: int) -> None:
        """Agents disabled from t_k on leave the lockstep (and say so once)."""
        for ns in self.lockstep.awaited:
            if self.world.disabled(ns):
                self.lockstep.retire(ns)
                self.get_logger().warn(
                    f"t = {stamp_ns * 1e-9:.3f} s: {ns} disabled (scenario fault): motors off, "
                    f"no more sensor streams, no period waits for it"
                )

    def destroy_node(self):
        self.world.close()
        return super().destroy_node()


def _spin_in_lockstep(node: SimBridge) -> None:
    executor = LeanExecutor()
    executor.add_node(node)
    try:
        node.run(executor)
    finally:
        executor.remove_node(node)


def main(args=None) -> int:
    return run_node(SimBridge, "sim_bridge", args, spin=_spin_in_lockstep)


if __name__ == "__main__":
    sys.exit(main())
