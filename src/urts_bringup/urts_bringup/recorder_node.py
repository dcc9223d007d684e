"""recorder: every topic of the run (or the ones named) into ``output`` as MCAP (core: urts_bringup.recording).

Thin rclpy shell: every ``discovery_period`` wall seconds it looks up the graph's topics and subscribes to each
new one, raw (the CDR bytes, not decoded), with a QoS every publisher of it is compatible with: reliable where
every publisher is reliable, transient-local where every one is (the map), and a deep reader queue, so that a
burst while the file is written is not lost. The file is finished when the node shuts down (the launcher
stops it last).

The subscriptions belong to a second node, ``recorder_reader``, which no executor spins: every
``DRAIN_PERIOD_S`` the recorder takes whatever each of them holds, oldest first, stamped with rmw's reception
and source times. Taken one callback at a time by rclpy's executor, which rebuilds its wait set of some 60
subscriptions for every wake-up, the 1800 messages of a sim second had cost a whole CPU second, more than any
node but the sim (docs/BENCHMARKS.md, "Session 9").
"""

from __future__ import annotations

import importlib

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from urts_bringup.recording import McapRecording
from urts_common.lean_executor import LeanExecutor
from urts_common.lean_node import LeanNode
from urts_common.node_main import run_node

#: Reader queue per topic: a reader this deep keeps every message of a 100 Hz stream through a 10 s stall.
READER_DEPTH = 1000
#: Wall seconds between two drains of the subscriptions (a 100 Hz stream at RTF 2 queues 4 messages meanwhile).
DRAIN_PERIOD_S = 0.02


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Type``."""
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class Recorder(LeanNode):
    def __init__(self, **node_kwargs):
        super().__init__("recorder", **node_kwargs)
        output = self.declare_parameter(
            "output", "", ParameterDescriptor(description="MCAP file to write (its folder must exist)", read_only=True)
        ).value
        named = self.declare_parameter(
            "topics",
            "",
            ParameterDescriptor(description="Comma-separated topics to record; empty: every topic", read_only=True),
        ).value
        period = self.declare_parameter(
            "discovery_period",
            0.2,
            ParameterDescriptor(description="How often the graph is looked up for new topics, wall s", read_only=True),
        ).value
        if not output:
            raise ValueError("parameter output: the MCAP file to write is not given")
        self.wanted = {name.strip() for name in named.split(",") if name.strip()}
        self.recording = McapRecording(open(output, "wb"))
        # its own name: the launcher's `-r __node:=recorder` would otherwise rename it too
        self.reader = LeanNode("recorder_reader", context=self.context, use_global_arguments=False)
        self.subscriptions_by_topic = {}
        self._discover()
        self.create_timer(float(period), self._discover)

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscriptions_by_topic or (self.wanted and topic not in self.wanted) or len(types) != 1:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=READER_DEPTH,
                reliability=_common(
                    publishers, "reliability", ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
                ),
                durability=_common(
                    publishers, "durability", DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE
                ),
            )
            try:
                self.recording.add_topic(topic, types[0], offered_qos_yaml([p.qos_profile for p in publishers]))
            except (OSError, ValueError, LookupError) as exc:  # no .msg text: an action's generated message
                self.get_logger().warning(f"{topic} ({types[0]}) not recorded: no message definition ({exc})")
                self.subscriptions_by_topic[topic] = None
                continue
            self.subscriptions_by_topic[topic] = self.reader.create_subscription(
                message_class(types[0]), topic, _never_called, qos, raw=True
            )

    def drain(self) -> None:
        """Write every message the subscriptions hold, in the order they were received."""
        taken = []
        for topic, subscription in self.subscriptions_by_topic.items():
            if subscription is None:
                continue
            with subscription.handle:
                while (got := subscription.handle.take_message(subscription.msg_type, True)) is not None:
                    data, info = got
                    taken.append((info["received_timestamp"], info["source_timestamp"], topic, data))
        taken.sort(key=lambda item: item[0])
        for received, sent, topic, data in taken:
            self.recording.write(topic, data, received, sent)

    def destroy_node(self):
        self.drain()
        self.recording.close()
        self.reader.destroy_node()
        return super().destroy_node()


def _never_called(_data) -> None:
    """The reader node is never spun: :meth:`Recorder.drain` takes its messages."""


def spin_draining(node: Recorder) -> None:
    """Serve the recorder's timer and services, and drain its subscriptions every DRAIN_PERIOD_S."""
    executor = LeanExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok(context=node.context):
            executor.spin_once(timeout_sec=DRAIN_PERIOD_S)
            node.drain()
    finally:
        executor.remove_node(node)


def offered_qos_yaml(profiles) -> str:
    """The publishers' QoS as rosbag2 stores it in a channel's ``offered_qos_profiles`` metadata (``ros2 bag
    play`` offers it again: the map transient-local, the sensor streams best-effort)."""

    def duration(d):
        sec, nsec = divmod(int(d.nanoseconds), 1_000_000_000)
        return f"\n    sec: {sec}\n    nsec: {nsec}"

    return "".join(
        f"- history: {int(q.history)}\n  depth: {int(q.depth)}\n  reliability: {int(q.reliability)}\n"
        f"  durability: {int(q.durability)}\n  deadline:{duration(q.deadline)}\n  lifespan:{duration(q.lifespan)}\n"
        f"  liveliness: {int(q.liveliness)}\n  liveliness_lease_duration:{duration(q.liveliness_lease_duration)}\n"
        f"  avoid_ros_namespace_conventions: {str(bool(q.avoid_ros_namespace_conventions)).lower()}\n"
        for q in profiles
    )


def _common(publishers, policy: str, strict, loose):
    """``strict`` when every publisher offers it, else ``loose`` (a reader asking for more than a writer
    offers does not match it)."""
    return strict if all(getattr(p.qos_profile, policy) == strict for p in publishers) else loose


def main(args=None) -> int:
    return run_node(Recorder, "recorder", args, spin=spin_draining)
