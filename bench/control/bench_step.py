"""Controller step time per agent: one control period of observer (28), law (18),
feedback linearization (21) with its dynamics terms M, H (pybullet for the biped)
and, for the UAV, the Section IV.C reference generator.

    ./urts exec .venv/bin/python bench/control/bench_step.py [--steps 5000]

Gains come from the standalone specs (src/urts_control/specs/*.yaml) through
the on-disk design cache (synthesised on the first run). Each agent is
stepped along its spec's reference with the state on the reference plus a
small perturbation, so every branch a real period takes runs. Prints median
and p95 in ms; the targets are < 0.2 ms (UAV) and < 1 ms (biped). Quote the
machine load it prints: the figures are single-threaded wall times.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from urts_control.simulate import build_controller, load_spec, reference_at

SPECS = Path(__file__).resolve().parents[2] / "src" / "urts_control" / "specs"
TARGET_MS = {"uav": 0.2, "biped": 1.0}


def bench(spec_path: Path, steps: int) -> dict:
    spec = load_spec(spec_path)
    controller, design, _ = build_controller(spec)
    rng = np.random.default_rng(0)
    n = len(spec.dof_names)
    times = np.empty(steps)
    for k in range(steps):
        t = k * spec.period
        noise_x, noise_v = 0.01 * rng.standard_normal(n), 0.01 * rng.standard_normal(n)
        if spec.agent == "uav":
            position, velocity, acceleration, yaw, yaw_rate, yaw_acc = reference_at(spec, t)
            pose = np.r_[position, 0.0, 0.0, yaw] + noise_x
            rates = np.r_[velocity, 0.0, 0.0, yaw_rate] + noise_v
            start = time.perf_counter()
            controller.step(pose, rates, position, velocity, acceleration, yaw, yaw_rate, yaw_acc)
        else:
            q, qd, qdd = reference_at(spec, t)
            start = time.perf_counter()
            controller.step(q + noise_x, qd + noise_v, q, qd, qdd)
        times[k] = time.perf_counter() - start
    times = times[steps // 10 :] * 1e3  # drop warm-up
    return {
        "agent": spec.agent,
        "states": design.aug.n_states,
        "median_ms": float(np.median(times)),
        "p95_ms": float(np.percentile(times, 95)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=5000)
    args = parser.parse_args()
    print(f"nproc {os.cpu_count()}, load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    for name in ("uav_helix.yaml", "biped_joints.yaml"):
        r = bench(SPECS / name, args.steps)
        verdict = "meets" if r["p95_ms"] < TARGET_MS[r["agent"]] else "MISSES"
        print(
            f"{r['agent']:6s} N={r['states']:3d}  median {r['median_ms']:.3f} ms  p95 {r['p95_ms']:.3f} ms  "
            f"({verdict} the {TARGET_MS[r['agent']]} ms target at p95)"
        )


if __name__ == "__main__":
    main()
