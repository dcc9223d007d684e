"""The default mission over several seeds (issue 10, must-show "The default mission, 5 runs with seeds 1-5").

    ./urts exec python bench/mission/seeds.py [--seeds 1 2 3 4 5] [--duration 120] [--domain-id 180] [--out out/seeds]

Each run is ``./urts run --seed N --duration D --no-record`` of the built-in default scenario, one after another.
Printed per seed: the run's end, RTF, falls, lockstep misses, victims found and served, tasks done, the "no motion
for behaviour" errors in its log, and each biped's distance and last behaviour (working: anything but FALLEN,
FAILED, LOST_CONTROL, RECOVERING). Not a CI test: a run is minutes of wall time.
"""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NOT_WORKING = {"FALLEN", "FAILED", "LOST_CONTROL", "RECOVERING"}


def run(seed: int, duration: float, domain_id: int, out: Path) -> dict:
    run_dir = out / f"seed_{seed}"
    cmd = [str(ROOT / "urts"), "run", "--seed", str(seed), "--duration", str(duration), "--no-record"]
    cmd += ["--domain-id", str(domain_id), "--out", str(run_dir)]
    print(f"$ {' '.join(cmd)}", flush=True)
    result = subprocess.run(cmd, capture_output=True, text=True)
    log = result.stdout + result.stderr
    (out / f"seed_{seed}.log").write_text(log)
    summary = json.loads((run_dir / "summary.json").read_text())
    agents = json.loads((run_dir / "report.json").read_text())["agents"]
    bipeds = {ns: a for ns, a in agents.items() if a["type"] == "biped"}
    row = {
        "seed": seed,
        "exit": result.returncode,
        "rtf": summary["real_time_factor"],
        "falls": summary["falls"],
        "lockstep_misses": summary["lockstep_misses"],
        "victims": f"{summary['victims_found']}/{summary['victims_total']} found, {summary['victims_served']} served",
        "no_motion_errors": log.count("no motion for behaviour"),
        "bipeds": {ns: (a["distance_travelled_m"], a["final_behavior"]) for ns, a in bipeds.items()},
        "all_bipeds_working": all(a["final_behavior"] not in NOT_WORKING for a in bipeds.values()),
        "mission": summary.get("end_reason"),
    }
    print(f"  {json.dumps(row)}", flush=True)
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--duration", type=float, default=120.0)
    parser.add_argument("--domain-id", type=int, default=180)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "seeds")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = [run(seed, args.duration, args.domain_id, args.out) for seed in args.seeds]
    (args.out / "seeds.json").write_text(json.dumps(rows, indent=2))
    print(
        f"falls {sum(r['falls'] for r in rows)}, 'no motion' errors {sum(r['no_motion_errors'] for r in rows)}, "
        f"runs with every biped working at the end {sum(r['all_bipeds_working'] for r in rows)} of {len(rows)}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
