"""The launcher's own small rclpy node: watches /clock, /detections and /mission for progress and --duration."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Optional, Set

import rclpy
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock

from urts_common import topics
from urts_common.conversions import seconds


@dataclass
class Progress:
    sim_time: float = 0.0
    first_clock_wall: Optional[float] = None
    first_clock_sim: float = 0.0
    victims_found: Set[str] = field(default_factory=set)
    mission: Optional[object] = None

    def real_time_factor(self) -> float:
        if self.first_clock_wall is None:
            return 0.0
        wall = time.monotonic() - self.first_clock_wall
        return (self.sim_time - self.first_clock_sim) / wall if wall > 0 else 0.0


class Monitor:
    def __init__(self):
        from urts_interfaces.msg import MissionStatus, TargetDetectionArray
        rclpy.init(args=None, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = Node("urts_launcher")
        self.progress = Progress()
        qos = topics.qos_profiles()
        self.node.create_subscription(Clock, topics.CLOCK, self._on_clock, qos_profile_sensor_data)
        self.node.create_subscription(TargetDetectionArray, topics.DETECTIONS, self._on_detections, qos["events"])
        self.node.create_subscription(MissionStatus, topics.MISSION, self._on_mission, qos["latched"])

    def _on_clock(self, msg: Clock) -> None:
        t = seconds(msg.clock)
        if self.progress.first_clock_wall is None:
            self.progress.first_clock_wall = time.monotonic()
            self.progress.first_clock_sim = t
        self.progress.sim_time = max(self.progress.sim_time, t)

    def _on_detections(self, msg) -> None:
        for d in msg.detections:
            self.progress.victims_found.add(d.victim_id)

    def _on_mission(self, msg) -> None:
        self.progress.mission = msg

    def spin_once(self, timeout: float) -> None:
        rclpy.spin_once(self.node, timeout_sec=timeout)

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown()
