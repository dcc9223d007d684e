"""Where a mission's CPU goes (issue 12, "A profile first"): per node, per topic, per lockstep period.

    ./urts exec python bench/mission/profile.py [SCENARIO.yaml] [--duration 40] [--seed 1] [--domain-id 103]
        [--out out/profile] [--json out/profile/profile.json] [--launcher-args="--background-niceness 0"]

Runs ``./urts run`` once (recording on, as users run it) and reports:

* CPU seconds and the share of all CPU per process, read from /proc every second for every descendant of the
  launcher (the last reading before a process exits; the launcher itself included), each named as the launcher
  names it (a node's label, an agent's namespace or ``all-but-sim`` for a composed process, ``--compose``);
* per topic: messages and bytes per sim second, from the run's ``run.mcap`` (every topic is recorded), and the
  nodes that subscribe, read from the ROS graph by a probe node in this process every 5 s while the run goes on
  (the last look is kept; the recorder, which subscribes to everything, is left out);
* per agent: the mean wall time the sim waited for its controller's answer in a lockstep period (the sim
  bridge's ``mean_answer_wait_ms<namespace>`` diagnostics, t_0 excluded) and its missed periods.

Not a CI test: the figures depend on the machine and its load (``nproc`` and the load average are printed).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench" / "sim_rtf"))
from run import cpu_seconds  # noqa: E402  (the sim-only bench's /proc reader)


def children_of() -> dict:
    """{pid: parent pid} of every process now."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parents[int(entry.name)] = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                pass
    return parents


def descendants(root: int) -> list:
    parents = children_of()
    found, frontier = [], [root]
    while frontier:
        pid = frontier.pop()
        found.append(pid)
        frontier.extend(child for child, parent in parents.items() if parent == pid)
    return found


def label_of(pid: int) -> str:
    """``/ns/node`` from a node's ``--ros-args -r __node:=... -r __ns:=...``, else the program."""
    args = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    args = [a.decode(errors="replace") for a in args if a]
    remaps = dict(a.split(":=", 1) for a in args if a.startswith("__node:=") or a.startswith("__ns:="))
    if "__node" in remaps:
        return f"{remaps.get('__ns', '').rstrip('/')}/{remaps['__node']}"
    return " ".join(Path(a).name for a in args[:3])


#: The launcher's line for each child it starts (again): its label and pid.
STARTED = re.compile(r"started (\S+) \(pid (\d+)\)")


class CpuSampler(threading.Thread):
    """The last CPU reading of every process under ``root`` (pid -> (label, CPU s)), once a second; ``labels``
    (pid -> label, from the launcher's output) name the children, ``label_of`` the rest."""

    def __init__(self, root: int):
        super().__init__(daemon=True)
        self.root, self.readings, self.labels, self.done = root, {}, {}, threading.Event()

    def run(self) -> None:
        while not self.done.wait(1.0):
            for pid in descendants(self.root):
                try:
                    label = self.readings.get(pid, (None,))[0] or label_of(pid)
                    self.readings[pid] = (label, cpu_seconds(pid))
                except OSError:
                    pass

    def per_label(self) -> dict:
        totals = defaultdict(float)
        for pid, (label, cpu) in self.readings.items():
            label = self.labels.get(pid, label)
            if pid in self.labels or "launcher" in label or "urts" in label:
                totals[label] += cpu
        return dict(totals)


def subscribers_by_topic(domain_id: int, stop: threading.Event, graph: dict, every_s: float = 5.0) -> None:
    """Fill ``graph`` with {topic: [subscriber node names]} of the graph on ``domain_id``, looked up by a new probe
    node every ``every_s`` wall seconds until ``stop``; the last look at a running mission is kept. (One look at
    60 s missed a short run, and one probe node started with the run kept seeing only the launcher's
    subscriptions.)"""
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy

    while not stop.wait(every_s):
        rclpy.init()
        node = rclpy.create_node("urts_profile_probe")
        try:
            end = time.monotonic() + 3.0  # discovery of the mission's participants
            while time.monotonic() < end and not stop.is_set():
                rclpy.spin_once(node, timeout_sec=0.2)
            seen = {
                topic: sorted(
                    f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                    for i in node.get_subscriptions_info_by_topic(topic)
                    if i.node_name not in ("recorder", "recorder_reader", "urts_profile_probe")
                )
                for topic, _ in node.get_topic_names_and_types()
            }
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
        if not stop.is_set() and sum(map(len, seen.values())) > sum(map(len, graph.values())):
            graph.clear()
            graph.update(seen)


def read_recording(mcap_path: Path, sim_seconds: float):
    """One pass over a run's recording: ({topic: (messages per sim s, bytes per sim s)}, {namespace: (mean answer
    wait ms, missed periods)} from the last sim bridge diagnostics)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    counts, sizes, last = defaultdict(int), defaultdict(int), {}
    with mcap_path.open("rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages():
            counts[channel.topic] += 1
            sizes[channel.topic] += len(message.data)
            if channel.topic == "/diagnostics":
                for status in deserialize_message(message.data, DiagnosticArray).status:
                    if status.name.startswith("sim_bridge"):
                        last = {kv.key: kv.value for kv in status.values}
    traffic = {t: (counts[t] / sim_seconds, sizes[t] / sim_seconds) for t in counts}
    prefix = "mean_answer_wait_ms"
    waits = {
        key[len(prefix) :]: (float(value), int(last.get("missed_steps" + key[len(prefix) :], 0)))
        for key, value in last.items()
        if key.startswith(prefix)
    }
    return traffic, waits


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?")
    parser.add_argument("--duration", type=float, default=40.0, help="sim seconds (default 40)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--domain-id", type=int, default=103)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "profile")
    parser.add_argument("--json", type=Path, help="write the figures here too")
    parser.add_argument("--launcher-args", default="", help="more arguments for ./urts run (one string)")
    args = parser.parse_args(argv)
    cmd = [
        str(ROOT / "urts"),
        "run",
        *([args.scenario] if args.scenario else []),
        "--duration",
        str(args.duration),
        "--seed",
        str(args.seed),
        "--domain-id",
        str(args.domain_id),
        "--out",
        str(args.out),
        *args.launcher_args.split(),
    ]
    print("profile:", " ".join(cmd), f"(nproc {os.cpu_count()}, load {os.getloadavg()[0]:.2f})", flush=True)
    started = time.monotonic()
    launcher = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    sampler = CpuSampler(launcher.pid)
    sampler.start()
    graph, stop_probe = {}, threading.Event()
    probe = threading.Thread(target=subscribers_by_topic, args=(args.domain_id, stop_probe, graph), daemon=True)
    probe.start()
    tail = []
    for line in launcher.stdout:
        tail = (tail + [line])[-40:]
        if line.startswith("[launcher] started") and (child := STARTED.search(line)):
            sampler.labels[int(child.group(2))] = child.group(1)
        if "summary:" in line or "progress" in line.lower():
            print(line.rstrip(), flush=True)
    code = launcher.wait()
    stop_probe.set()
    sampler.done.set()
    sampler.join()
    probe.join(timeout=30)
    wall = time.monotonic() - started
    summary_path = args.out / "summary.json"
    if not summary_path.exists():
        sys.exit(f"profile: the run wrote no summary.json (exit {code}):\n{''.join(tail)}")
    summary = json.loads(summary_path.read_text())
    sim_s = float(summary["sim_time_s"])
    cpu = sampler.per_label()
    total_cpu = sum(cpu.values())
    traffic, waits = read_recording(args.out / "run.mcap", sim_s)

    print(
        f"\n{sim_s:.1f} sim s in {summary['wall_time_s']:.1f} wall s (RTF {summary['real_time_factor']:.3f}x), "
        f"exit {code}; CPU {total_cpu:.1f} s of {wall * (os.cpu_count() or 1):.0f} available"
    )
    print("\n| process | CPU s | share | CPU s per sim s |\n|---|---|---|---|")
    for label, seconds in sorted(cpu.items(), key=lambda kv: -kv[1]):
        print(f"| {label} | {seconds:.1f} | {100 * seconds / total_cpu:.1f} % | {seconds / sim_s:.3f} |")
    print("\n| topic | msg per sim s | kB per sim s | subscribers |\n|---|---|---|---|")
    for topic, (rate, size) in sorted(traffic.items(), key=lambda kv: -kv[1][0]):
        subs = graph.get(topic, [])
        print(f"| {topic} | {rate:.1f} | {size / 1e3:.1f} | {len(subs)}: {', '.join(subs)} |")
    print("\n| agent | mean answer wait per period (wall ms) | missed periods |\n|---|---|---|")
    for ns, (wait_ms, missed) in sorted(waits.items()):
        print(f"| {ns} | {wait_ms:.2f} | {missed} |")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(
            json.dumps(
                {
                    "command": cmd,
                    "summary": summary,
                    "cpu_s": cpu,
                    "traffic": traffic,
                    "subscribers": graph,
                    "lockstep_waits": waits,
                },
                indent=1,
            )
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
