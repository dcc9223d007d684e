"""Issue 12, item 3: a composed launch (--compose all-but-sim: every node but the sim bridge and the recorder in one
process, one executor) puts every node on the graph under its own name, each with its own parameters, and stops
cleanly on SIGINT, with no orphan and no traceback."""

import signal
import subprocess
import time

import pytest
from support import (
    SHORT_SCENARIO,
    RosProbe,
    assert_stopped_in_time,
    child_pids,
    launcher_cmd,
    pid_alive,
    signal_and_wait,
)

from urts_bringup.node_plan import COMPOSE_ALL_BUT_SIM, plan_nodes
from urts_common.scenario import load_scenario

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

#: Nodes on the graph that the plan does not list: the recorder's reader and the launcher's monitor.
HELPER_NODES = {"/recorder_reader", "/urts_launcher"}


def test_a_composed_launch_keeps_every_node_on_the_graph_with_its_parameters_and_stops_cleanly(
    ros_env, domain_id, tmp_path
):
    from rclpy.qos import qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock

    planned, _ = plan_nodes(load_scenario(SHORT_SCENARIO), str(SHORT_SCENARIO), "/tmp/unused.mcap")
    expected = {spec.label for spec in planned} | HELPER_NODES
    launcher = subprocess.Popen(
        launcher_cmd(SHORT_SCENARIO, "--compose", COMPOSE_ALL_BUT_SIM, "--duration", "600", "--out", tmp_path / "run"),
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        with RosProbe(domain_id) as probe:
            graph = wait_for_nodes(probe, expected, timeout=90)
            assert graph == expected, f"missing {sorted(expected - graph)}, unexpected {sorted(graph - expected)}"
            lockstep = {
                ns: parameter(probe, f"{ns}/controller", "reference_lockstep")
                for ns in ("/team_1/uav", "/team_1/biped_2")
            }
            assert lockstep == {"/team_1/uav": False, "/team_1/biped_2": True}, lockstep
            assert probe.wait_for_message(Clock, "/clock", qos_profile_sensor_data, timeout=60) is not None
    finally:
        out, stopped_in = signal_and_wait(launcher)
    (tmp_path / "launcher.log").write_text(out)
    assert f"started {COMPOSE_ALL_BUT_SIM} (pid" in out, out[-3000:]
    assert launcher.returncode == 128 + signal.SIGINT, out[-3000:]
    assert_stopped_in_time(out, stopped_in)
    assert "Traceback" not in out and "SIGKILL sent" not in out, out[-5000:]
    pids = child_pids(out)
    assert len(pids) == 3 and not [p for p in pids if pid_alive(p)], "orphan child processes"


def wait_for_nodes(probe, expected: set, timeout: float) -> set:
    """The graph's fully qualified node names (the probe's left out) once it holds ``expected``, or at the timeout."""
    end = time.monotonic() + timeout
    while True:
        names = {f"{ns.rstrip('/')}/{name}" for name, ns in probe.node.get_node_names_and_namespaces()}
        names.discard(f"/{probe.node.get_name()}")
        if expected <= names or time.monotonic() > end:
            return names
        probe.spin(0.2)


def parameter(probe, node: str, name: str):
    """``name``'s value on ``node``, through the node's own parameter service."""
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    client = probe.node.create_client(GetParameters, f"{node}/get_parameters")
    try:
        assert client.wait_for_service(timeout_sec=20), f"{node}: no parameter service"
        future = client.call_async(GetParameters.Request(names=[name]))
        end = time.monotonic() + 20
        while not future.done() and time.monotonic() < end:
            probe.executor.spin_once(timeout_sec=0.05)
        assert future.done(), f"{node}: no answer for {name}"
        return parameter_value_to_python(future.result().values[0])
    finally:
        probe.node.destroy_client(client)
