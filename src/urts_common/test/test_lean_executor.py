"""LeanExecutor against rclpy's SingleThreadedExecutor over real DDS (one process, its own domain): each test runs
with both and holds what they share."""

import threading
import time

import pytest

pytestmark = pytest.mark.system  # DDS: run one at a time (README, Tests)

rclpy = pytest.importorskip("rclpy")
from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import GetParameters, SetParameters  # noqa: E402
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from support import free_domain_id  # noqa: E402

from urts_common.lean_executor import LeanExecutor  # noqa: E402


@pytest.fixture
def context():
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=free_domain_id())
    yield context
    rclpy.try_shutdown(context=context)


@pytest.fixture(params=[SingleThreadedExecutor, LeanExecutor], ids=["rclpy", "lean"])
def make(request, context):
    """``make(*nodes)``: an executor of the test's kind spinning ``nodes``; the nodes are destroyed at the end."""
    made = []

    def make(*nodes):
        executor = request.param(context=context)
        for node in nodes:
            executor.add_node(node)
        made.append((executor, nodes))
        return executor

    yield make
    for executor, nodes in made:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()


def spin_until(executor, condition, timeout=5.0) -> bool:
    end = time.monotonic() + timeout
    while not condition() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    return condition()


def subscribed(executor, publisher, count=1) -> bool:
    return spin_until(executor, lambda: publisher.get_subscription_count() >= count)


def test_subscriptions_get_the_message_with_or_without_its_info_or_raw(context, make):
    node = Node("lx_subs", context=context)
    plain, with_info, raw = [], [], []
    node.create_subscription(String, "lx_topic", plain.append, 10)
    node.create_subscription(String, "lx_topic", lambda msg, info: with_info.append((msg, info)), 10)
    node.create_subscription(String, "lx_topic", raw.append, 10, raw=True)
    pub = node.create_publisher(String, "lx_topic", 10)
    executor = make(node)
    assert subscribed(executor, pub, 3)
    pub.publish(String(data="hello"))
    assert spin_until(executor, lambda: plain and with_info and raw)
    assert plain[0].data == "hello"
    msg, info = with_info[0]
    assert msg.data == "hello" and info["source_timestamp"] > 0
    assert isinstance(raw[0], bytes) and b"hello" in raw[0]


def test_a_system_clock_timer_fires_at_its_period(context, make):
    node = Node("lx_timer", context=context)
    fired = []
    node.create_timer(0.05, lambda: fired.append(time.monotonic()))
    executor = make(node)
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.1)
    assert 6 <= len(fired) <= 11


def test_a_sim_time_timer_follows_the_clock_topic(context, make):
    sim = Node("lx_sim", context=context, parameter_overrides=[Parameter("use_sim_time", value=True)])
    driver = Node("lx_clock", context=context)
    fired = []
    sim.create_timer(0.1, lambda: fired.append(sim.get_clock().now().nanoseconds))
    clock_pub = driver.create_publisher(Clock, "/clock", 10)
    executor = make(sim, driver)
    assert subscribed(executor, clock_pub)
    end = time.monotonic() + 0.3
    while time.monotonic() < end:  # the wall clock runs, sim time does not
        executor.spin_once(timeout_sec=0.05)
    assert fired == []
    for stamp_ns in range(50_000_000, 1_000_000_001, 50_000_000):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(stamp_ns, 1_000_000_000)
        clock_pub.publish(msg)
        assert spin_until(executor, lambda: sim.get_clock().now().nanoseconds == stamp_ns)
    spin_until(executor, lambda: len(fired) >= 10, timeout=1.0)
    assert len(fired) == 10 and fired[-1] == 1_000_000_000


def test_parameter_services_answer_another_nodes_client(context, make):
    server = Node("lx_params", context=context)
    server.declare_parameter("gain", 1.0)
    client_node = Node("lx_client", context=context)
    set_client = client_node.create_client(SetParameters, "/lx_params/set_parameters")
    get_client = client_node.create_client(GetParameters, "/lx_params/get_parameters")
    executor = make(server, client_node)
    assert spin_until(executor, lambda: set_client.service_is_ready() and get_client.service_is_ready())
    value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=2.5)
    future = set_client.call_async(SetParameters.Request(parameters=[ParameterMsg(name="gain", value=value)]))
    executor.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.done() and future.result().results[0].successful
    assert server.get_parameter("gain").value == 2.5
    future = get_client.call_async(GetParameters.Request(names=["gain"]))
    executor.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.done() and future.result().values[0].double_value == 2.5


def test_entities_created_and_destroyed_in_callbacks(context, make):
    node = Node("lx_entities", context=context)
    calls, late = [], []

    def first(msg):
        calls.append("first")
        if node.destroy_subscription(second):
            late.append(node.create_subscription(String, "lx_late", lambda m: calls.append("late"), 10))

    node.create_subscription(String, "lx_topic", first, 10)
    second = node.create_subscription(String, "lx_topic", lambda msg: calls.append("second"), 10)
    pub = node.create_publisher(String, "lx_topic", 10)
    late_pub = node.create_publisher(String, "lx_late", 10)
    executor = make(node)
    assert subscribed(executor, pub, 2)
    pub.publish(String(data="x"))
    time.sleep(0.3)  # both subscriptions hold the message before the pass that takes it
    assert spin_until(executor, lambda: "first" in calls)
    spin_until(executor, lambda: False, timeout=0.3)
    assert calls == ["first"]  # the second subscription, destroyed by the first's callback, is not called
    assert subscribed(executor, late_pub)
    late_pub.publish(String(data="y"))
    pub.publish(String(data="z"))
    assert spin_until(executor, lambda: calls.count("first") == 2 and "late" in calls)
    assert "second" not in calls


def spin_in_a_thread(executor):
    """(thread, outcome): the thread spins ``executor`` until it ends; ``outcome``, how it ended."""
    outcome = []

    def spin():
        try:
            executor.spin()
            outcome.append("returned")
        except ExternalShutdownException:
            outcome.append("external shutdown")

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    return thread, outcome


def test_a_node_added_and_removed_while_spinning(context, make):
    first = Node("lx_first", context=context)
    executor = make(first)
    thread, _ = spin_in_a_thread(executor)
    time.sleep(0.2)
    added = Node("lx_added", context=context)
    fired = []
    added.create_timer(0.02, lambda: fired.append(1))
    executor.add_node(added)
    end = time.monotonic() + 3.0
    while not fired and time.monotonic() < end:
        time.sleep(0.01)
    assert fired
    executor.remove_node(added)
    time.sleep(0.1)
    count = len(fired)
    time.sleep(0.3)
    assert len(fired) == count
    rclpy.shutdown(context=context)
    thread.join(timeout=5.0)
    assert not thread.is_alive()
    added.destroy_node()


def test_spin_once_returns_after_its_timeout_when_nothing_is_ready(context, make):
    executor = make(Node("lx_idle", context=context))
    executor.spin_once(timeout_sec=0.0)  # what discovery brought
    for timeout in (0.2, 0.0):
        start = time.monotonic()
        executor.spin_once(timeout_sec=timeout)
        assert timeout <= time.monotonic() - start < timeout + 0.15


def test_a_callbacks_exception_comes_out_of_spin_once(context, make):
    node = Node("lx_raises", context=context)

    def boom():
        raise RuntimeError("boom")

    node.create_timer(0.01, boom)
    executor = make(node)
    with pytest.raises(RuntimeError, match="boom"):
        spin_until(executor, lambda: False, timeout=2.0)


def test_shutting_the_context_down_ends_spin_with_external_shutdown(context, make):
    executor = make(Node("lx_spun", context=context))
    thread, outcome = spin_in_a_thread(executor)
    time.sleep(0.3)  # the spin waits
    rclpy.shutdown(context=context)
    thread.join(timeout=5.0)
    assert outcome == ["external shutdown"]
