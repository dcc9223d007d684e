"""A mission with 1, 2 and 3 teams of 3 agents: real-time factor and total memory (issue 12, "Scale").

    ./urts exec python bench/mission/scale.py [--teams 1 2 3] [--duration 10] [--repeats 1] [--domain-id 170]
        [--out out/scale] [--launcher-args="--compose agent"]

Each run is ``./urts run`` (recording on, as users run it) of bench/sim_rtf/three_teams.yaml cut to its first N
teams, with the mission's controllers (the sim-only bench's ``control: none`` dropped), for ``--duration`` sim
seconds. It reports the run's real-time factor (its summary.json) and the peak of the summed resident memory
(VmRSS, read from /proc every second) of the launcher and every process under it. Repeats alternate over the
team counts, so that the load of the machine falls on each count alike; ``nproc`` and the load average are
printed. Not a CI test: the figures depend on the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
TEAMS_SCENARIO = ROOT / "bench" / "sim_rtf" / "three_teams.yaml"
sys.path.insert(0, str(Path(__file__).resolve().parent))
from profile import descendants  # noqa: E402  (this folder's /proc walker)


def rss_bytes(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    return 0


class RssSampler(threading.Thread):
    """The peak, over once-a-second readings, of the summed VmRSS of ``root`` and its descendants."""

    def __init__(self, root: int):
        super().__init__(daemon=True)
        self.root, self.peak, self.done = root, 0, threading.Event()

    def run(self) -> None:
        while not self.done.wait(1.0):
            total = 0
            for pid in descendants(self.root):
                try:
                    total += rss_bytes(pid)
                except OSError:
                    pass
            self.peak = max(self.peak, total)


def scenario_with(teams: int, folder: Path) -> Path:
    """three_teams.yaml cut to its first ``teams`` teams, with the mission's default control."""
    doc = yaml.safe_load(TEAMS_SCENARIO.read_text())
    doc["teams"] = doc["teams"][:teams]
    doc.pop("control", None)
    doc["name"] = f"scale_{teams}_teams"
    path = folder / f"scale_{teams}_teams.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def run_once(teams: int, duration: float, domain_id: int, out: Path, launcher_args: list, folder: Path) -> dict:
    run_dir = out / f"teams_{teams}_{domain_id}"
    cmd = [
        str(ROOT / "urts"),
        "run",
        str(scenario_with(teams, folder)),
        "--duration",
        str(duration),
        "--domain-id",
        str(domain_id),
        "--out",
        str(run_dir),
        *launcher_args,
    ]
    print(f"$ {' '.join(cmd)}", flush=True)
    launcher = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    sampler = RssSampler(launcher.pid)
    sampler.start()
    code = launcher.wait()
    sampler.done.set()
    sampler.join()
    summary = json.loads((run_dir / "summary.json").read_text())
    result = {
        "teams": teams,
        "agents": 3 * teams,
        "exit": code,
        "sim_s": summary.get("sim_time_s"),
        "wall_s": summary.get("wall_time_s"),
        "rtf": summary["real_time_factor"],
        "peak_rss_mib": sampler.peak / 2**20,
    }
    print(
        f"  {teams} team(s): exit {code}, RTF {result['rtf']:.3f}x, peak RSS {result['peak_rss_mib']:.0f} MiB",
        flush=True,
    )
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teams", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--domain-id", type=int, default=170)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "scale")
    parser.add_argument("--launcher-args", default="", help="extra ./urts run arguments, one string")
    parser.add_argument("--json", type=Path, help="write the results here")
    args = parser.parse_args(argv)
    if any(not 1 <= n <= 3 for n in args.teams):
        parser.error(f"--teams: 1 to 3 (the bench scenario has 3 teams), got {args.teams}")
    print(f"nproc {os.cpu_count()}, load average {os.getloadavg()}", flush=True)
    results = []
    with tempfile.TemporaryDirectory() as folder:
        for repeat in range(args.repeats):
            for n in args.teams:
                results.append(
                    run_once(n, args.duration, args.domain_id, args.out, args.launcher_args.split(), Path(folder))
                )
    print(
        f"\nload average after {os.getloadavg()}\n\n| teams | agents | RTF (median) | peak RSS, MiB (median) | runs |"
    )
    print("|---|---|---|---|---|")
    for n in args.teams:
        mine = [r for r in results if r["teams"] == n]
        print(
            f"| {n} | {3 * n} | {statistics.median(r['rtf'] for r in mine):.3f}x | "
            f"{statistics.median(r['peak_rss_mib'] for r in mine):.0f} | {len(mine)} |"
        )
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0 if all(r["exit"] in (0, 3) for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
