"""Messages a node rejects: a logged reason and a /diagnostics status, and the node goes on as before.

Every node reads what others send through the strict readers of urts_common.conversions (or its own checks),
which raise :class:`~urts_common.conversions.InvalidMessage`. A callback wrapped by
:meth:`InputRejections.guard` then leaves the node's state as it was (the UAV goes on hovering or tracking its last
reference, the biped standing or walking its last plan), logs why at most every ``LOG_PERIOD_S`` per topic, and
publishes one ``DiagnosticStatus`` (level WARN, ``<node>: rejected input``) whose values count the rejections per
topic, so that a supervisor, the recording and the ros2 CLI see them (issue 13, item 6). Once there is one, the
status is published again every ``REPORT_PERIOD_S`` (as diagnostic_updater does): /diagnostics is volatile, and a
reader that matched late (discovery between busy processes takes seconds) still gets the counts.
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from urts_common import topics
from urts_common.conversions import InvalidMessage, make_header

#: Per topic, the reason of a rejection is logged at most this often (wall s); the count is in every status.
LOG_PERIOD_S = 5.0
#: s of the node's clock between two publications of the status once a message was rejected
REPORT_PERIOD_S = 1.0


class InputRejections:
    """The rejections of one node (see the module docstring)."""

    def __init__(self, node):
        self.node = node
        self.counts: dict[str, int] = {}
        self._logged_at: dict[str, float] = {}
        self._pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, topics.qos_profiles()["events"])
        self._last_reason = ""
        node.create_timer(REPORT_PERIOD_S, self._report)

    def guard(self, topic: str, callback: Callable) -> Callable:
        """``callback`` that rejects (:meth:`reject`) the message it raises InvalidMessage for; with the same
        arity, since rclpy passes the MessageInfo only to a callback that takes two arguments. ``topic`` is
        reported as the node resolves it (``reference`` in /team_1/uav is /team_1/uav/reference)."""

        def rejecting_invalid(*args):
            try:
                callback(*args)
            except InvalidMessage as exc:
                self.reject(topic, str(exc))

        try:
            inspect.signature(callback).bind(object())
        except TypeError:
            return lambda msg, info: rejecting_invalid(msg, info)
        return lambda msg: rejecting_invalid(msg)

    def reject(self, topic: str, reason: str) -> None:
        """Count, log (throttled per topic) and report one rejected message on ``topic`` (resolved here)."""
        topic = self.node.resolve_topic_name(topic)
        self.counts[topic] = self.counts.get(topic, 0) + 1
        now = time.monotonic()
        if now - self._logged_at.get(topic, -LOG_PERIOD_S) >= LOG_PERIOD_S:
            self._logged_at[topic] = now
            self.node.get_logger().warning(f"{topic}: message rejected ({self.counts[topic]} so far): {reason}")
        self._last_reason = f"{topic}: {reason}"
        self._report()

    def _report(self) -> None:
        if not self.counts:
            return
        name = self.node.get_fully_qualified_name()
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN,
            name=f"{name}: {topics.REJECTED_INPUT_STATUS}",
            hardware_id=self.node.get_namespace(),
            message=self._last_reason,
            values=[
                KeyValue(key=f"{topics.REJECTED_COUNT_KEY}{t}", value=str(n)) for t, n in sorted(self.counts.items())
            ],
        )
        stamp = self.node.get_clock().now().to_msg()
        self._pub.publish(DiagnosticArray(header=make_header(stamp, ""), status=[status]))
