"""What recording a run to run.mcap costs (issue 11: it must not cut the real-time factor by more than 10 %).

Runs the default mission ``--runs`` times each with and without the recorder, alternating (the box is shared:
alternating spreads its load over both), for ``--duration`` sim s each, and prints each run's real-time
factor, the medians, their ratio and the recording's size.

    ./urts exec python bench/mission/recording_cost.py [--runs 2] [--duration 30] [--domain-id 101]
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def run_once(duration: float, domain: int, out: Path, record: bool) -> float:
    cmd = [str(ROOT / "urts"), "run", "--duration", str(duration), "--domain-id", str(domain), "--out", str(out)]
    if not record:
        cmd.append("--no-record")
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    found = re.search(r"real-time factor ([0-9.]+)x", result.stdout)
    # 3: the duration ran out before the mission completed, as a short run's does (README)
    if result.returncode not in (0, 3) or not found:
        sys.exit(f"run failed (exit {result.returncode}):\n{result.stdout[-3000:]}{result.stderr[-2000:]}")
    return float(found.group(1))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--domain-id", type=int, default=101)
    args = parser.parse_args(argv)
    rtf = {True: [], False: []}
    size = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.runs):
            for record in (False, True):
                out = Path(tmp) / f"{'rec' if record else 'plain'}{k}"
                rtf[record].append(run_once(args.duration, args.domain_id, out, record))
                if record:
                    size.append((out / "run.mcap").stat().st_size)
                print(
                    f"run {k + 1}, {'recording' if record else 'no recording'}: RTF {rtf[record][-1]:.3f}x", flush=True
                )
    plain, recorded = statistics.median(rtf[False]), statistics.median(rtf[True])
    print(
        f"median RTF: {plain:.3f}x without, {recorded:.3f}x with recording; ratio {recorded / plain:.3f} "
        f"(cost {100 * (1 - recorded / plain):.1f} %); run.mcap {statistics.median(size) / 1e6:.1f} MB for "
        f"{args.duration:g} sim s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
