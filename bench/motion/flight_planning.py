"""UAV flight planning against the route's length: wall time and traced memory of ``core.flight.plan_flight``.

    ./urts exec python bench/motion/flight_planning.py [--baseline-src DIR]

A FLY decision plans the whole remaining search route; on the soak's 140 m x 140 m area that is 1.5 km. Each
route (a lawnmower at 10 m) is planned in both yaw modes; the time is the median of ``--repeats`` plans, the
peak comes from ``tracemalloc`` in a plan of its own. ``--baseline-src`` names another checkout's ``src`` (e.g.
``git worktree add /tmp/base 2d7da5a`` then ``--baseline-src /tmp/base/src``): its plan_flight runs side by side
and the largest differences between the two references are printed.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

from urts_motion.core import flight

ROUTES = ((140.0, 10), (30.0, 4), (8.0, 2))  # (side m, lanes)


def _baseline(src: Path):
    """The core.flight module of another checkout, imported under its own name (its path_smoothing with it)."""
    core = src / "urts_motion" / "urts_motion" / "core"
    package = "baseline_motion_core"
    spec = importlib.util.spec_from_file_location(package, core / "__init__.py", submodule_search_locations=[str(core)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[package] = module
    spec.loader.exec_module(module)
    return importlib.import_module(f"{package}.flight")


def _measure(plan, route, params, repeats: int):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        reference = plan(route, params)
        times.append(time.perf_counter() - start)
    tracemalloc.start()
    plan(route, params)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return reference, statistics.median(times), peak / 2**20


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-src", type=Path)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    baseline = _baseline(args.baseline_src) if args.baseline_src else None
    for side, lanes in ROUTES:
        route = flight.lawnmower(side, side, lanes, 10.0)
        length = float(np.linalg.norm(np.diff(route, axis=0), axis=1).sum())
        for mode in ("heading", "fixed"):
            params = flight.FlightParams(yaw_mode=mode)
            ref, seconds, peak = _measure(flight.plan_flight, route, params, args.repeats)
            line = f"{side:5.0f} m, {lanes:2d} lanes ({length:6.0f} m, {ref.t[-1]:5.0f} s) {mode:7s}: "
            line += f"{seconds:.3f} s, peak {peak:5.1f} MiB"
            if baseline is not None:
                base_params = baseline.FlightParams(yaw_mode=mode)
                old, old_seconds, old_peak = _measure(baseline.plan_flight, route, base_params, args.repeats)
                n = min(len(old.t), len(ref.t))
                worst = {
                    name: float(np.abs(getattr(old, name)[:n] - getattr(ref, name)[:n]).max())
                    for name in ("position", "velocity", "acceleration", "yaw")
                }
                line += f" | baseline {old_seconds:.3f} s, peak {old_peak:5.1f} MiB, samples {len(old.t)}/{len(ref.t)}"
                line += ", largest differences " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items())
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
