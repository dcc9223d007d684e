"""An rclpy Node whose publishers and subscriptions carry no default QoS-event handlers.

rclpy gives every publisher and subscription two event handlers by default (incompatible QoS, incompatible type:
a warning each), and each is a waitable that every executor pass adds to the wait set and checks again in Python.
In one process that holds an agent's four nodes those are some sixty waitables per pass, and a pass runs for every
message taken: measured, a process of four nodes took 1445 us of CPU per message with the default handlers and
722 us without (docs/BENCHMARKS.md, "Session 16"). The warnings are not lost where they matter: an incompatible
peer is told on its own side (rclpy's and rclcpp's defaults log it there), and our own nodes share their profiles
(urts_common.topics), which the tests hold. A handler that is asked for (``event_callbacks`` given) is kept.
"""

from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node


class LeanNode(Node):
    """rclpy.node.Node, without the default QoS-event handlers (module docstring); otherwise the same."""

    def create_publisher(self, *args, event_callbacks=None, **kwargs):
        if event_callbacks is None:
            event_callbacks = PublisherEventCallbacks(use_default_callbacks=False)
        return super().create_publisher(*args, event_callbacks=event_callbacks, **kwargs)

    def create_subscription(self, *args, event_callbacks=None, **kwargs):
        if event_callbacks is None:
            event_callbacks = SubscriptionEventCallbacks(use_default_callbacks=False)
        return super().create_subscription(*args, event_callbacks=event_callbacks, **kwargs)
