"""The launcher's own small rclpy node: watches /clock, /detections and /mission for progress and the run's end,
and records for the run report each agent's odometry and behaviour, the victims served and who held each task
(/tasks), each agent's health (/mission), the area seen (/coverage) and the sim's lockstep misses (/diagnostics)."""

from __future__ import annotations

import faulthandler
import threading
import time
from dataclasses import dataclass

import rclpy
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from urts_bringup.run_report import Recording
from urts_common import topics
from urts_common.conversions import seconds
from urts_common.lean_executor import LeanExecutor
from urts_common.lean_node import LeanNode

#: Wall seconds a supervisor round spends at most on queued messages (the rest of the round watches the children).
MAX_TAKEN_S = 0.05


@dataclass
class Progress:
    sim_time: float = 0.0
    first_clock_wall: float | None = None
    first_clock_sim: float = 0.0
    last_clock_wall: float | None = None
    mission: object | None = None

    def clock_silence(self, wall_now: float) -> float | None:
        """Wall s since the last /clock, or None before the first."""
        return None if self.last_clock_wall is None else wall_now - self.last_clock_wall

    def real_time_factor(self) -> float:
        if self.first_clock_wall is None:
            return 0.0
        wall = time.monotonic() - self.first_clock_wall
        return (self.sim_time - self.first_clock_sim) / wall if wall > 0 else 0.0


#: Wall s the launcher's own DDS teardown may take at the end of a run (Monitor.close)
CLOSE_TIMEOUT_S = 5.0


class Monitor:
    def __init__(self, agents=()):
        """``agents``: the namespaces whose odom and behavior are recorded."""
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import OccupancyGrid, Odometry

        from urts_interfaces.msg import BehaviorState, MissionStatus, TargetDetectionArray, TaskArray

        rclpy.init(args=None, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = LeanNode("urts_launcher")
        self.executor = LeanExecutor()
        self.executor.add_node(self.node)
        self.taken = 0  # callbacks run: spin_once goes on while the last call ran one
        self.progress = Progress()
        self.recording = Recording()
        qos = topics.qos_profiles()
        self._subscribe(Clock, topics.CLOCK, self._on_clock, qos_profile_sensor_data)
        self._subscribe(TargetDetectionArray, topics.DETECTIONS, self.recording.on_detections, qos["detections"])
        self._subscribe(MissionStatus, topics.MISSION, self._on_mission, qos["latched"])
        self._subscribe(TaskArray, topics.TASKS, self.recording.on_tasks, qos["latched"])
        self._subscribe(OccupancyGrid, topics.COVERAGE, self.recording.on_coverage, qos["map"])
        self._subscribe(DiagnosticArray, topics.DIAGNOSTICS, self.recording.on_diagnostics, qos["events"])
        self.restarting_pub = self.node.create_publisher(String, topics.RESTARTING, qos["events"])
        for ns in agents:
            self._subscribe(
                Odometry,
                f"{ns}/{topics.ODOM_THROTTLED}",
                lambda msg, ns=ns: self.recording.on_odom(ns, msg),
                qos["sensor"],
            )
            self._subscribe(
                BehaviorState,
                f"{ns}/{topics.BEHAVIOR}",
                lambda msg, ns=ns: self.recording.on_behavior(ns, msg),
                qos["latched"],
            )

    def _on_clock(self, msg: Clock) -> None:
        t = seconds(msg.clock)
        if self.progress.first_clock_wall is None:
            self.progress.first_clock_wall = time.monotonic()
            self.progress.first_clock_sim = t
        self.progress.sim_time = max(self.progress.sim_time, t)
        self.progress.last_clock_wall = time.monotonic()

    def _on_mission(self, msg) -> None:
        self.progress.mission = msg
        self.recording.on_mission(msg)

    def announce_restart(self, agent: str) -> None:
        """Tell the sim that a node of ``agent`` on its lockstep path is starting again."""
        self.restarting_pub.publish(String(data=agent))

    def _subscribe(self, msg_type, topic, callback, qos) -> None:
        def counted(msg):
            self.taken += 1
            callback(msg)

        self.node.create_subscription(msg_type, topic, counted, qos)

    def spin_once(self, timeout: float) -> None:
        """Wait up to ``timeout`` for a message, then take every one already queued (at most ``MAX_TAKEN_S`` of
        wall time): one message per supervisor round fell behind /clock and the odometry, and the keep-last
        queues then dropped what the summary counts (a node's rejected inputs)."""
        self.executor.spin_once(timeout_sec=timeout)
        end = time.monotonic() + MAX_TAKEN_S
        while time.monotonic() < end:
            before = self.taken
            self.executor.spin_once(timeout_sec=0.0)
            if self.taken == before:
                return

    def drain(self, seconds: float) -> None:
        """Take what is still queued (for up to ``seconds``): the /tasks that served the last victim may
        come after the /mission that called the mission complete."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self, timeout: float = CLOSE_TIMEOUT_S) -> bool:
        """Tear the launcher's node and context down; False when that did not end within ``timeout`` wall s (it
        goes on in a daemon thread, and the caller exits without it). A Fast DDS 2.14 writer's deletion once never
        returned here, after every child had stopped and the report was written (docs/decisions.md, session 21):
        a run's end must not hang on its last DDS call. Should the stuck call hold the GIL, the C-level
        faulthandler watchdog ends the process (exit 1, with a traceback) ``timeout`` s later."""

        def teardown():
            self.executor.shutdown()
            self.node.destroy_node()
            rclpy.try_shutdown()

        faulthandler.dump_traceback_later(2 * timeout, exit=True)
        worker = threading.Thread(target=teardown, name="dds-teardown", daemon=True)
        worker.start()
        worker.join(timeout)
        if worker.is_alive():
            return False
        faulthandler.cancel_dump_traceback_later()
        return True
