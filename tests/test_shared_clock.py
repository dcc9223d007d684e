"""Issue 12: the nodes of one process take /clock through one subscription (urts_common.node_main.share_clock), and
the sim bridge sets its own sim time without subscribing to the /clock it publishes (clock_driver). Real DDS on
loopback, in a context of its own."""

import os
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from urts_common.node_main import clock_driver, share_clock


@pytest.fixture
def context(domain_id):
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _node(context, name, sim_time=True):
    return rclpy.create_node(name, context=context, parameter_overrides=[Parameter("use_sim_time", value=sim_time)])


def _clock_readers(publisher, settle_s=1.0) -> int:
    """The /clock subscriptions matched to ``publisher`` once discovery has settled."""
    deadline = time.monotonic() + settle_s
    while time.monotonic() < deadline:
        time.sleep(0.05)
    return publisher.get_subscription_count()


def test_a_process_of_three_sim_time_nodes_has_one_clock_subscription_and_every_node_follows_it(context):
    nodes = [_node(context, f"composed_{i}") for i in range(3)]
    share_clock(nodes)
    source = _node(context, "clock_source", sim_time=False)
    publisher = source.create_publisher(Clock, "/clock", 1)
    assert _clock_readers(publisher) == 1  # three without sharing

    executor = SingleThreadedExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and any(n.get_clock().now().nanoseconds != 5_250_000_000 for n in nodes):
        publisher.publish(Clock(clock=rclpy.time.Time(seconds=5, nanoseconds=250_000_000).to_msg()))
        executor.spin_once(timeout_sec=0.05)
    assert [n.get_clock().now().nanoseconds for n in nodes] == [5_250_000_000] * 3
    assert all(n.get_parameter("use_sim_time").value for n in nodes)


def test_the_clock_publisher_sets_its_own_sim_time_without_a_clock_subscription(context):
    bridge = _node(context, "bridge")
    set_time = clock_driver(bridge)
    publisher = bridge.create_publisher(Clock, "/clock", 1)
    assert _clock_readers(publisher) == 0
    set_time(7_010_000_000)
    assert bridge.get_clock().now().nanoseconds == 7_010_000_000
    assert bridge.get_parameter("use_sim_time").value
    assert clock_driver(_node(context, "on_wall_time", sim_time=False)) is None
