"""urts_motion benchmarks: pattern generation time for 20 steps, IK time per sample,
and (with --walk) the pybullet closed-loop walks with their figures.

    .venv/bin/python bench/motion/run.py [--walk]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
for pkg in ("urts_common", "urts_motion"):
    sys.path.insert(0, str(ROOT / "src" / pkg))
sys.path.insert(0, str(ROOT / "src" / "urts_motion" / "test"))

from urts_motion.core.kinematics import biped_ik, rot_z  # noqa: E402
from urts_motion.core.walking import WalkingModel, plan_walk  # noqa: E402


def best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--walk", action="store_true", help="also run the pybullet walks")
    args = ap.parse_args()
    model = WalkingModel()
    # 20 steps: 19 steps of 0.09 m along the path plus the closing step.
    length = 19 * model.params.footsteps.step_length
    path = [[0.0, 0.0], [length, 0.0]]
    pattern = plan_walk(model, path)
    n_steps = len(pattern.timeline.steps)
    best, median = best_of(lambda: plan_walk(model, path), 5)
    print(f"pattern generation, {n_steps} steps, {len(pattern.t)} samples at {model.params.dt * 1e3:.0f} ms: "
          f"best {best * 1e3:.1f} ms, median {median * 1e3:.1f} ms")
    robot = model.robot
    rot = rot_z(pattern.pelvis_yaw)
    g = pattern.gait
    k = len(pattern.t)

    def batch():
        biped_ik(robot, pattern.pelvis, rot, g.ankle["left"], g.foot_rotation["left"], g.ankle["right"], g.foot_rotation["right"])

    best, _ = best_of(batch, 10)
    print(f"IK, vectorised over {k} samples: {best / k * 1e6:.2f} us per sample (both legs)")
    idx = np.random.default_rng(0).integers(0, k, 2000)

    def single():
        for i in idx:
            biped_ik(robot, pattern.pelvis[i], rot[i], g.ankle["left"][i], g.foot_rotation["left"][i],
                     g.ankle["right"][i], g.foot_rotation["right"][i])

    best, _ = best_of(single, 3)
    print(f"IK, one sample per call: {best / len(idx) * 1e6:.1f} us per sample (both legs)")
    if args.walk:
        from walking_sim import simulate_walk

        for name, pts in (("straight 3 m", [[0, 0], [3, 0]]), ("L 1.5+1.5 m", [[0, 0], [1.5, 0], [1.5, 1.5]])):
            p = plan_walk(model, pts)
            t0 = time.perf_counter()
            rec = simulate_walk(p, physics_hz=1000.0, implicit=True)
            wall = time.perf_counter() - t0
            steps = p.timeline.steps
            speed = p.path.length / (steps[-1].t_land - steps[0].t_start)
            err = np.linalg.norm(rec.base[-1, :2] - np.array(pts[-1]))
            ss = rec.single_support
            print(f"{name}: fell={rec.fell}, {len(steps)} steps, walking speed {speed:.3f} m/s, final error {err * 100:.1f} cm, "
                  f"base z min {rec.base[:, 2].min():.3f} m, tilt max {np.degrees(rec.tilt.max()):.2f} deg, "
                  f"ZMP inside {100 * rec.zmp_inside_fraction():.2f} % of {ss.sum()} SS samples "
                  f"(median margin {np.median(rec.zmp_margin[ss]) * 1e3:.1f} mm), sim {rec.t[-1]:.1f} s in {wall:.1f} s wall")


if __name__ == "__main__":
    main()
