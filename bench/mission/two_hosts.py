"""A mission spread over two hosts (issue 12, "Scale"): the ground on one, the team on the other, plain DDS between.

    sudo ./urts exec python bench/mission/two_hosts.py [SCENARIO.yaml] [--duration 120] [--domain-id 90]
        [--out out/two_hosts]

The two hosts are two network namespaces made here (root only), joined by a veth pair and nothing else: "ground"
(10.210.0.1) runs ``urts run --only ground`` (the sim bridge, the ground station, the viewer and the recorder, with
the run's report), "team" (10.210.0.2) runs ``urts run --only team_1 --no-record`` (every agent's nodes, the
controllers and with them the lockstep's answers). Each side discovers the other as two LAN hosts would: DDS
discovery on its subnet (``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``) with the other host as a static peer
(``ROS_STATIC_PEERS``), and Fast DDS on UDP only (``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``): on one machine its
shared-memory transport would otherwise carry the data between the "hosts" past the veth. Nothing leaves the two
namespaces. Each side's log goes to ``--out``/<host>_host.log. Prints each side's exit, the ground's summary
(victims found and served, falls, lockstep misses, the real-time factor) and the bytes that crossed the veth each
way; removes the namespaces at the end.

Default scenario: the short mission (src/urts_bringup/scenarios/short.yaml). Not a CI test: about two minutes.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SHORT = ROOT / "src" / "urts_bringup" / "scenarios" / "short.yaml"
#: (namespace suffix, veth end, address) of each host
HOSTS = {"ground": ("vg", "10.210.0.1"), "team": ("vt", "10.210.0.2")}


def sh(command: str) -> None:
    subprocess.run(command, shell=True, check=True)


def make_hosts(tag: str) -> dict:
    """Two namespaces joined by a veth pair; {host: namespace name}."""
    names = {host: f"urts_{host}_{tag}" for host in HOSTS}
    for name in names.values():
        sh(f"ip netns add {name}")
    (g_if, _), (t_if, _) = HOSTS["ground"], HOSTS["team"]
    sh(f"ip link add {g_if} netns {names['ground']} type veth peer name {t_if} netns {names['team']}")
    for host, (link, address) in HOSTS.items():
        ns = f"ip netns exec {names[host]}"
        # no IPv6: its router and neighbour solicitations are not the mission's traffic
        sh(f"{ns} sysctl -qw net.ipv6.conf.all.disable_ipv6=1 net.ipv6.conf.default.disable_ipv6=1")
        sh(f"{ns} ip link set lo up && {ns} ip addr add {address}/24 dev {link} && {ns} ip link set {link} up")
        # multicast (DDS discovery) leaves by the veth
        sh(f"{ns} ip route add 224.0.0.0/4 dev {link}")
    return names


def veth_bytes(namespace: str, link: str) -> tuple[int, int]:
    """(received, sent) bytes of ``link`` in ``namespace`` (/proc/net/dev)."""
    out = subprocess.run(
        ["ip", "netns", "exec", namespace, "cat", "/proc/net/dev"], capture_output=True, text=True, check=True
    ).stdout
    fields = next(line for line in out.splitlines() if line.strip().startswith(f"{link}:")).split(":")[1].split()
    return int(fields[0]), int(fields[8])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=str(SHORT))
    parser.add_argument("--duration", type=float, default=120.0)
    parser.add_argument("--domain-id", type=int, default=90)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "two_hosts")
    args = parser.parse_args(argv)
    if os.geteuid() != 0:
        print("two_hosts: makes network namespaces: run it as root", file=sys.stderr)
        return 2
    names = make_hosts(str(os.getpid()))
    children = {}
    try:
        args.out.mkdir(parents=True, exist_ok=True)
        common = ["--duration", str(args.duration), "--domain-id", str(args.domain_id)]
        runs = {
            "team": [args.scenario, "--only", "team_1", "--no-record", "--out", str(args.out / "team"), *common],
            "ground": [args.scenario, "--only", "ground", "--out", str(args.out), *common],
        }
        for host, run_args in runs.items():  # the team first: the sim's t_0 waits for its controllers anyway
            peer = next(address for other, (_, address) in HOSTS.items() if other != host)
            env = dict(
                os.environ,
                ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
                ROS_STATIC_PEERS=peer,
                FASTDDS_BUILTIN_TRANSPORTS="UDPv4",
            )
            command = ["ip", "netns", "exec", names[host], str(ROOT / "urts"), "run", *run_args]
            print(f"[{host}] {shlex.join(command)}", flush=True)
            log = open(args.out / f"{host}_host.log", "w")
            children[host] = (subprocess.Popen(command, env=env, stdout=log, stderr=subprocess.STDOUT), log)
        codes = {host: proc.wait(timeout=args.duration * 20 + 300) for host, (proc, _) in children.items()}
        received, sent = veth_bytes(names["ground"], HOSTS["ground"][0])
        print(f"exit codes: {codes}")
        print(f"over the veth: ground -> team {sent / 1e6:.1f} MB, team -> ground {received / 1e6:.1f} MB")
        summary = json.loads((args.out / "summary.json").read_text())
        keys = ("end_reason", "victims_found", "victims_served", "falls", "lockstep_misses", "sim_time_s")
        print({k: summary.get(k) for k in keys} | {"real_time_factor": summary.get("real_time_factor")})
        return 0 if all(code in (0, 3) for code in codes.values()) else 1
    finally:
        for proc, log in children.values():
            if proc.poll() is None:
                proc.terminate()
                proc.wait(timeout=30)
            log.close()
        for name in names.values():
            subprocess.run(["ip", "netns", "del", name], check=False)


if __name__ == "__main__":
    sys.exit(main())
