"""Issue 13, item 8: isolation. Two missions started at once on different ROS_DOMAIN_IDs do not see each other,
and a mission's DDS traffic stays on loopback by default.

The loopback check runs the launcher in a network namespace of its own (``unshare -n``, root only) that has,
besides ``lo``, one veth interface with an address and the default route, as a host's LAN card would be: every
packet that leaves by it is counted in the namespace's /proc/net/dev. The same count for a node started with
ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET shows that the check sees DDS traffic when there is some.
"""

import collections
import contextlib
import os
import shlex
import subprocess
import sys
import time

import pytest
from support import SHORT_SCENARIO, RosProbe, free_domain_id, launcher_cmd

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

#: A LAN-like interface in the namespace: an address, the default route, no IPv6 (its router and neighbour
#: solicitations would be counted too; switched off before the links come up, which is when they are sent: a
#: fresh clone's run counted one packet when the switch came after).
PRIVATE_NETWORK = (
    "ip link set lo up && ip link add v0 type veth peer name v1 && "
    "sysctl -qw net.ipv6.conf.v0.disable_ipv6=1 net.ipv6.conf.v1.disable_ipv6=1 && "
    "ip addr add 10.200.0.1/24 dev v0 && ip link set v0 up && ip link set v1 up && ip route add default dev v0"
)
#: The interface's transmitted packets (/proc/net/dev: 8 receive fields, then transmit bytes, transmit packets)
SENT = "grep ' v0:' /proc/net/dev | cut -d: -f2 | awk '{print $10}'"
#: A node that talks for 3 s: publishes, and so announces itself, on its discovery range.
TALKER = (
    "import rclpy, time; from std_msgs.msg import String; rclpy.init(); n = rclpy.create_node('talker'); "
    "p = n.create_publisher(String, 'chatter', 10); end = time.monotonic() + 3\n"
    "while time.monotonic() < end: p.publish(String(data='x')); rclpy.spin_once(n, timeout_sec=0.1)\n"
    "rclpy.shutdown()"
)


def private_network_available() -> bool:
    try:
        return subprocess.run(["unshare", "-n", "true"], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def run_in_private_network(command: list, env: dict, timeout: float) -> tuple:
    """(completed process, packets sent on the LAN-like interface while ``command`` ran) of ``command`` run in a new
    network namespace."""
    script = f"{PRIVATE_NETWORK} && {SENT} && {shlex.join(map(str, command))}; rc=$?; {SENT}; exit $rc"
    done = subprocess.run(
        ["unshare", "-n", "sh", "-c", script], env=env, capture_output=True, text=True, timeout=timeout
    )
    lines = done.stdout.strip().splitlines()
    return done, int(lines[-1]) - int(lines[0])


def env_without_discovery_range(domain_id: int) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS")}
    return dict(env, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")


@pytest.mark.skipif(not private_network_available(), reason="needs root for a network namespace (unshare -n)")
def test_a_mission_sends_nothing_off_loopback_while_a_subnet_node_does(tmp_path):
    env = env_without_discovery_range(free_domain_id())
    talker, sent = run_in_private_network(
        [sys.executable, "-c", TALKER], dict(env, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET"), 60
    )
    assert talker.returncode == 0, talker.stderr[-2000:]
    assert sent > 0, "a SUBNET node sent nothing on the LAN interface: this check would not see DDS traffic"

    mission, sent = run_in_private_network(
        launcher_cmd(SHORT_SCENARIO, "--out", tmp_path, "--duration", "2", "--no-record"), env, 240
    )
    assert mission.returncode == 3, mission.stdout[-3000:] + mission.stderr[-3000:]  # 3: the duration ended it
    assert "summary:" in mission.stdout
    assert sent == 0, f"the mission sent {sent} packets off loopback"


class GraphWatch(RosProbe):
    """A probe kept on one domain for a whole test: the newest /clock it got, and the most copies of each node name
    and the most /clock publishers it saw in the graph at one time.

    One probe lives as long as the missions: a fresh probe every few seconds starts its discovery over, and on a
    loaded 2-core host two missions' ~30 participants and their node lists (transient-local) may take longer to
    reach it than a short probe lives (decisions.md, session 18)."""

    def __init__(self, domain_id: int):
        from rclpy.qos import qos_profile_sensor_data
        from rosgraph_msgs.msg import Clock

        super().__init__(domain_id, "isolation_probe")
        self.newest_clock = None
        self.most_copies = collections.Counter()
        self.most_clock_publishers = 0
        self.node.create_subscription(Clock, "/clock", self._on_clock, qos_profile_sensor_data)

    def _on_clock(self, msg) -> None:
        self.newest_clock = msg.clock.sec

    def look(self, seconds: float) -> None:
        self.spin(seconds)
        names = collections.Counter(
            f"{ns.rstrip('/')}/{n}" for n, ns in self.node.get_node_names_and_namespaces() if n != "isolation_probe"
        )
        self.most_copies |= names  # the larger count of each name
        self.most_clock_publishers = max(self.most_clock_publishers, self.node.count_publishers("/clock"))


def test_two_missions_on_two_domains_do_not_see_each_other(tmp_path):
    domains = (free_domain_id(), free_domain_id(1))
    assert domains[0] != domains[1]
    launchers = []
    with contextlib.ExitStack() as probes_open:
        watches = [probes_open.enter_context(GraphWatch(domain)) for domain in domains]
        try:
            for k, domain in enumerate(domains):
                env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain))
                cmd = launcher_cmd(SHORT_SCENARIO, "--out", tmp_path / f"run{k}", "--duration", "3", "--no-record")
                launchers.append(
                    subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
                )
            deadline = time.monotonic() + 240
            while any(p.poll() is None for p in launchers) and time.monotonic() < deadline:  # both missions, whole
                for watch in watches:
                    watch.look(0.1)
            outputs = [p.communicate(timeout=30)[0] for p in launchers]
        finally:
            for p in launchers:
                if p.poll() is None:
                    p.kill()
                    p.wait()
    for domain, watch, out in zip(domains, watches, outputs):
        seen = (domain, watch.newest_clock, watch.most_copies)
        assert watch.newest_clock is not None and watch.most_copies["/sim_bridge"] > 0, (seen, out[-3000:])
        # the other mission's nodes have the same names: seen, each would be there twice
        assert max(watch.most_copies.values()) == 1 and watch.most_clock_publishers == 1, seen
    for p, out in zip(launchers, outputs):
        assert p.returncode == 3, out[-3000:]
        assert "lockstep misses 0" in out, out[-3000:]
