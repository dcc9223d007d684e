"""Mission soak (issue 13, item 7): a mission that does not end, run for 30 sim minutes; RSS and latency over time.

    ./urts exec python bench/mission/soak.py [SCENARIO.yaml] [--duration 1800] [--domain-id 150] [--out out/soak]
        [--record] [--sample-s 10] [--warm-up 600]

Runs ``./urts run`` on ``SCENARIO`` (default bench/mission/soak.yaml: one UAV and one biped searching a 140 m x
140 m area, which neither finishes in 30 sim minutes) to ``--duration`` sim s (Ctrl-C ends it early and judges
what ran), without the recorder unless ``--record`` (30 sim minutes of every topic is about 0.5 GB, and the
end-of-run report reads it all back). The launcher's progress lines are shown as it goes. Every ``--sample-s``
wall seconds it reads:

* the resident set (VmRSS, /proc) and CPU seconds of every process the launcher started, by the launcher's label
  (``/sim_bridge``, ``/team_1/uav`` for a composed agent, ...), and of the launcher itself;
* the sim bridge's latest lockstep status from /diagnostics (a probe node in this process, on the run's domain):
  sim time, real-time factor, and per agent the mean wall time from a period's publish to that agent's command
  (``mean_answer_wait_ms<ns>`` over ``answered_periods<ns>``): the topic latency that paces the lockstep, the
  measurement to the controller and its command back, through DDS and every node the controller waits on.

Figures, after the first ``--warm-up`` sim s (start-up: gains, caches, the first plans; the biped's process climbs to
its plateau over its first walks, 10-15 sim minutes in three runs: docs/decisions.md): per process, the RSS at the
start and the end of the soak window and a least-squares slope (MiB per sim minute); per agent, the mean answer
wait over the first and the last third of the window (from the counts, not an average of averages), and the same
for the real-time factor and each process's CPU per sim s. The verdict: no process grows by more than
``RSS_GROWTH_LIMIT`` (MiB and fraction, whichever is larger), and no agent's latency in the last third exceeds the
first's by more than ``LATENCY_RATIO_LIMIT`` times the host's slowdown (a fixed pure-Python workload timed in CPU
seconds every sample, ``host_probe_s``: a host that runs this machine slower, which /proc/stat's steal does not
always show, slows every process alike); exit 1 otherwise. Writes ``soak.json`` (every sample) and
``soak.png`` (RSS, latency and RTF against sim time) to ``--out``.

Not a CI test: half an hour of sim time is about an hour of wall time on a 2-core machine, and the latency depends
on the machine's load (``nproc`` and the load average are printed, and the share of CPU time the hypervisor gave
to other machines, /proc/stat's steal, per third: at 35-40 % steal every process's CPU per sim s doubled).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "bench" / "sim_rtf"))
from profile import STARTED  # noqa: E402  (this folder's launcher-output pattern)

from run import cpu_seconds  # noqa: E402  (the sim-only bench's /proc reader)
from scale import rss_bytes  # noqa: E402

SOAK_SCENARIO = HERE / "soak.yaml"
#: A process's RSS may grow by at most this many MiB or this fraction of its start, whichever is larger.
RSS_GROWTH_LIMIT = (10.0, 0.05)
#: The mean answer wait over the last third of the window over the first third, at most.
LATENCY_RATIO_LIMIT = 1.25


class LockstepProbe(threading.Thread):
    """The latest ``sim_bridge: lockstep`` status on /diagnostics of ``domain_id``, as {key: value}."""

    def __init__(self, domain_id: int):
        super().__init__(daemon=True)
        self.domain_id, self.latest, self.done = domain_id, {}, threading.Event()

    def run(self) -> None:
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor

        from urts_common import topics
        from urts_sim_bridge.conversions import LOCKSTEP_STATUS

        context = rclpy.Context()
        rclpy.init(context=context, domain_id=self.domain_id)
        node = rclpy.create_node("urts_soak_probe", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)

        def on_diagnostics(msg) -> None:
            for status in msg.status:
                if status.name == LOCKSTEP_STATUS:
                    self.latest = {kv.key: kv.value for kv in status.values}

        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, on_diagnostics, topics.qos_profiles()["events"])
        try:
            while not self.done.is_set():
                executor.spin_once(timeout_sec=0.2)
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=context)


def machine_jiffies() -> tuple[int, int]:
    """(steal, total) CPU jiffies of the machine so far (/proc/stat): the share the hypervisor gave to others."""
    fields = [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:9]]
    return fields[7], sum(fields)


def host_probe_s(repeats: int = 5) -> float:
    """CPU seconds of a fixed pure-Python workload (median of ``repeats``): it costs more when the host runs this
    machine slower (contention the hypervisor does not count as steal, a lower clock), not when this machine's
    own processes are busy (CPU time, not wall time)."""
    costs = []
    for _ in range(repeats):
        start, total = time.process_time(), 0
        for i in range(20_000):
            total += i * i
        costs.append(time.process_time() - start)
    return float(np.median(costs))


def read_process(pid: int) -> tuple[float, float] | None:
    """(RSS MiB, CPU s) of ``pid``, or None once it is gone."""
    try:
        return rss_bytes(pid) / 2**20, cpu_seconds(pid)
    except (OSError, IndexError, ValueError):
        return None


def sample(launcher_pid: int, labels: dict, lockstep: dict, started: float) -> dict | None:
    """One row: wall s, the lockstep status's figures, and {label: [RSS MiB, CPU s]} per live process."""
    if "sim_time" not in lockstep:
        return None
    processes = {}
    for pid, label in [(launcher_pid, "launcher"), *labels.items()]:
        reading = read_process(pid)
        if reading is not None and reading[0] > 0:  # a process exiting reads 0 resident
            processes[label] = list(reading)
    agents = sorted(k[len("answered_periods") :] for k in lockstep if k.startswith("answered_periods"))
    return {
        "wall_s": time.monotonic() - started,
        "sim_s": float(lockstep["sim_time"]),
        "rtf": float(lockstep["real_time_factor"]),
        "answer_wait": {
            ns: [float(lockstep[f"mean_answer_wait_ms{ns}"]), int(lockstep[f"answered_periods{ns}"])] for ns in agents
        },
        "processes": processes,
        "steal_total_jiffies": list(machine_jiffies()),
        "host_probe_s": host_probe_s(),
    }


def steal_share(first: dict, last: dict) -> float:
    """The machine's CPU time stolen by the hypervisor between two samples, as a share of all its CPU time."""
    (s0, t0), (s1, t1) = first["steal_total_jiffies"], last["steal_total_jiffies"]
    return (s1 - s0) / (t1 - t0) if t1 > t0 else float("nan")


def host_slowdown(window: list, thirds) -> float:
    """The host probe's median cost in the last third over the first (1.0 where samples lack it)."""
    costs = [[window[i].get("host_probe_s") for i in part] for part in (thirds[0], thirds[2])]
    if any(c is None for part in costs for c in part):
        return 1.0
    return float(np.median(costs[1]) / np.median(costs[0]))


def window_mean_wait(first: dict, last: dict, ns: str) -> float:
    """Mean answer wait (ms) over the periods answered between two samples, from their running means and counts."""
    (m0, n0), (m1, n1) = first["answer_wait"][ns], last["answer_wait"][ns]
    return (m1 * n1 - m0 * n0) / (n1 - n0) if n1 > n0 else float("nan")


def cpu_rate(rows: list, indices, label: str) -> float:
    """CPU s per sim s of ``label`` between the first and the last of ``rows[indices]`` that show it."""
    shown = [rows[i] for i in indices if label in rows[i]["processes"]]
    if len(shown) < 2 or shown[-1]["sim_s"] <= shown[0]["sim_s"]:
        return float("nan")
    first, last = shown[0], shown[-1]
    return (last["processes"][label][1] - first["processes"][label][1]) / (last["sim_s"] - first["sim_s"])


def analyse(rows: list, warm_up: float) -> dict:
    """The soak's figures and verdict from its samples after ``warm_up`` sim s (see the module doc)."""
    window = [r for r in rows if r["sim_s"] >= warm_up]
    if len(window) < 6:
        raise SystemExit(f"soak: {len(window)} samples after the warm-up: too short a run to judge")
    thirds = np.array_split(np.arange(len(window)), 3)
    a, b = window[thirds[0][0]], window[thirds[0][-1]]
    c, d = window[thirds[2][0]], window[thirds[2][-1]]
    span_min = (d["sim_s"] - a["sim_s"]) / 60.0
    # a process is judged if it ran through the window (a respawn keeps its label; one sample may miss it)
    labels = [label for label in a["processes"] if label in d["processes"]]
    rss, problems = {}, []
    for label in labels:
        seen = [i for i, r in enumerate(window) if label in r["processes"]]
        sims = np.array([window[i]["sim_s"] for i in seen]) / 60.0
        mib = np.array([window[i]["processes"][label][0] for i in seen])
        in_first, in_last = np.isin(seen, thirds[0]), np.isin(seen, thirds[2])
        start, end = float(np.median(mib[in_first])), float(np.median(mib[in_last]))
        slope = float(np.polyfit(sims, mib, 1)[0])
        cpu_first = cpu_rate(window, thirds[0], label)
        cpu_last = cpu_rate(window, thirds[2], label)
        rss[label] = {
            "start_mib": round(start, 1),
            "end_mib": round(end, 1),
            "peak_mib": round(float(mib.max()), 1),
            "slope_mib_per_sim_min": round(slope, 3),
            "cpu_s_per_sim_s_first_third": round(cpu_first, 4),
            "cpu_s_per_sim_s_last_third": round(cpu_last, 4),
        }
        if end - start > max(RSS_GROWTH_LIMIT[0], RSS_GROWTH_LIMIT[1] * start):
            problems.append(f"{label}: RSS {start:.1f} -> {end:.1f} MiB")
    host = host_slowdown(window, thirds)
    latency = {}
    for ns in window[0]["answer_wait"]:
        first, last = window_mean_wait(a, b, ns), window_mean_wait(c, d, ns)
        latency[ns] = {"first_third_ms": round(first, 3), "last_third_ms": round(last, 3)}
        latency[ns]["ratio"] = round(last / first, 3)
        # a host that ran this machine slower in the last third slows every process alike: judged per host speed
        latency[ns]["ratio_per_host_speed"] = round(last / first / host, 3)
        if not last <= LATENCY_RATIO_LIMIT * first * max(host, 1.0):
            problems.append(f"{ns}: mean answer wait {first:.2f} -> {last:.2f} ms (host slowdown {host:.2f}x)")
    rtf = [float(np.median([r["rtf"] for r in window[i[0] : i[-1] + 1]])) for i in (thirds[0], thirds[2])]
    steal = [steal_share(window[i[0]], window[i[-1]]) for i in (thirds[0], thirds[2])]
    return {
        "window_sim_s": [window[0]["sim_s"], window[-1]["sim_s"]],
        "window_sim_min": round(span_min, 2),
        "rss": rss,
        "answer_wait": latency,
        "rtf_first_third": round(rtf[0], 3),
        "rtf_last_third": round(rtf[1], 3),
        "steal_first_third": round(steal[0], 3),
        "steal_last_third": round(steal[1], 3),
        "host_slowdown_last_third": round(host, 3),
        "problems": problems,
    }


def plot(rows: list, figures: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sims = np.array([r["sim_s"] for r in rows]) / 60.0
    fig, (ax_rss, ax_wait, ax_rtf) = plt.subplots(3, 1, figsize=(9, 10), sharex=True)
    for label in figures["rss"]:
        ax_rss.plot(sims, [r["processes"].get(label, [np.nan])[0] for r in rows], label=label)
    ax_rss.set_ylabel("RSS (MiB)")
    ax_rss.legend(fontsize=7, ncol=2)
    for ns in figures["answer_wait"]:
        waits = [window_mean_wait(r0, r1, ns) for r0, r1 in zip(rows, rows[1:])]
        ax_wait.plot(sims[1:], waits, label=ns)
    ax_wait.set_ylabel("mean answer wait per period\n(wall ms, between samples)")
    ax_wait.legend(fontsize=7)
    ax_rtf.plot(sims, [r["rtf"] for r in rows])
    ax_rtf.set_ylabel("real-time factor")
    ax_rtf.set_xlabel("sim time (min)")
    for ax in (ax_rss, ax_wait, ax_rtf):
        ax.axvline(figures["window_sim_s"][0] / 60.0, color="grey", lw=0.8, ls="--")
        ax.grid(alpha=0.3)
    fig.suptitle("Mission soak: every process's RSS, the lockstep latency and the RTF (after the dashed line: judged)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=str(SOAK_SCENARIO))
    parser.add_argument("--duration", type=float, default=1800.0, help="sim seconds (default 1800)")
    parser.add_argument("--domain-id", type=int, default=150)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "soak")
    parser.add_argument("--record", action="store_true", help="run the recorder too (off by default)")
    parser.add_argument("--sample-s", type=float, default=10.0, help="wall seconds between samples")
    parser.add_argument("--warm-up", type=float, default=600.0, help="sim seconds left out of the figures")
    args = parser.parse_args(argv)
    cmd = [
        str(ROOT / "urts"),
        "run",
        args.scenario,
        "--duration",
        str(args.duration),
        "--domain-id",
        str(args.domain_id),
        "--out",
        str(args.out / "run"),
        *([] if args.record else ["--no-record"]),
    ]
    print("soak:", " ".join(cmd), f"(nproc {os.cpu_count()}, load {os.getloadavg()[0]:.2f})", flush=True)
    started = time.monotonic()
    probe = LockstepProbe(args.domain_id)
    probe.start()
    launcher = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    labels, tail, ending = {}, [], threading.Event()

    def follow() -> None:
        for line in launcher.stdout:
            tail.append(line)
            del tail[:-40]
            if line.startswith("[launcher]") and (child := STARTED.search(line)):
                labels[int(child.group(2))] = child.group(1)
            if line.startswith("[launcher] sim") or "summary:" in line:
                print(line.rstrip(), flush=True)
            if line.startswith("[launcher]") and ("stopping" in line or "summary:" in line):
                ending.set()  # the children are stopping: what they hold now is not the run's

    reader = threading.Thread(target=follow, daemon=True)
    reader.start()
    rows, interrupted = [], False
    try:
        while not ending.wait(args.sample_s) and launcher.poll() is None:
            row = sample(launcher.pid, dict(labels), dict(probe.latest), started)
            if row is not None:
                rows.append(row)
    except KeyboardInterrupt:  # judged on what ran so far
        interrupted = True
        launcher.send_signal(signal.SIGINT)
    code = launcher.wait()
    interrupted = interrupted or code in (128 + signal.SIGINT, 128 + signal.SIGTERM)  # stopped from outside
    reader.join(timeout=10)
    probe.done.set()
    probe.join(timeout=10)
    args.out.mkdir(parents=True, exist_ok=True)
    if code not in (0, 3) and not interrupted:
        print("".join(tail), file=sys.stderr)
        sys.exit(f"soak: the run ended with exit {code}")
    figures = analyse(rows, args.warm_up)
    (args.out / "soak.json").write_text(json.dumps({"command": cmd, "figures": figures, "samples": rows}, indent=1))
    plot(rows, figures, args.out / "soak.png")
    print(
        f"\nsoak: {rows[-1]['sim_s']:.0f} sim s in {rows[-1]['wall_s']:.0f} wall s, exit {code}; judged "
        f"{figures['window_sim_s'][0]:.0f}-{figures['window_sim_s'][1]:.0f} sim s; RTF "
        f"{figures['rtf_first_third']}x first third, {figures['rtf_last_third']}x last; CPU stolen by the "
        f"hypervisor {100 * figures['steal_first_third']:.0f} % first third, {100 * figures['steal_last_third']:.0f} % "
        "last (a loaded host slows every process: compare CPU shares, not seconds, across runs); host probe "
        f"{figures['host_slowdown_last_third']}x slower in the last third than in the first"
    )
    print("\n| process | RSS start MiB | RSS end MiB | slope MiB/sim min | CPU s per sim s, first / last third |")
    print("|---|---|---|---|---|")
    for label, r in figures["rss"].items():
        print(
            f"| {label} | {r['start_mib']} | {r['end_mib']} | {r['slope_mib_per_sim_min']} | "
            f"{r['cpu_s_per_sim_s_first_third']} / {r['cpu_s_per_sim_s_last_third']} |"
        )
    print("\n| agent | mean answer wait, first third (ms) | last third (ms) | ratio | ratio per host speed |")
    print("|---|---|---|---|---|")
    for ns, w in figures["answer_wait"].items():
        print(f"| {ns} | {w['first_third_ms']} | {w['last_third_ms']} | {w['ratio']} | {w['ratio_per_host_speed']} |")
    print(f"\nfigures: {args.out / 'soak.json'}, {args.out / 'soak.png'}")
    if figures["problems"]:
        print("GROWTH: " + "; ".join(figures["problems"]))
        return 1
    print(
        f"no growth: every process within {RSS_GROWTH_LIMIT[0]:g} MiB / {100 * RSS_GROWTH_LIMIT[1]:g} %, "
        f"every agent's latency within x{LATENCY_RATIO_LIMIT} (per host speed)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
