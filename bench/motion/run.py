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


def timed(fn, repeats):
    """Median wall and median CPU (process) time of ``repeats`` calls, in s.

    The dev box is shared: the CPU time shows what the code costs when other
    jobs stretch the wall time.
    """
    wall, cpu = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return float(np.median(wall)), float(np.median(cpu))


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
    wall, cpu = timed(lambda: plan_walk(model, path), 21)
    print(
        f"pattern generation, {n_steps} steps, {len(pattern.t)} samples at {model.params.dt * 1e3:.0f} ms: "
        f"median {wall * 1e3:.1f} ms wall, {cpu * 1e3:.1f} ms CPU (21 runs)"
    )
    robot = model.robot
    rot = rot_z(pattern.pelvis_yaw)
    g = pattern.gait
    k = len(pattern.t)

    def batch():
        biped_ik(
            robot,
            pattern.pelvis,
            rot,
            g.ankle["left"],
            g.foot_rotation["left"],
            g.ankle["right"],
            g.foot_rotation["right"],
        )

    wall, cpu = timed(batch, 21)
    print(
        f"IK, vectorised over {k} samples: median {wall / k * 1e6:.2f} us wall, {cpu / k * 1e6:.2f} us CPU per "
        "sample (both legs)"
    )
    idx = np.random.default_rng(0).integers(0, k, 2000)

    def single():
        for i in idx:
            biped_ik(
                robot,
                pattern.pelvis[i],
                rot[i],
                g.ankle["left"][i],
                g.foot_rotation["left"][i],
                g.ankle["right"][i],
                g.foot_rotation["right"][i],
            )

    wall, cpu = timed(single, 7)
    print(
        f"IK, one sample per call: median {wall / len(idx) * 1e6:.1f} us wall, {cpu / len(idx) * 1e6:.1f} us CPU "
        f"per sample (both legs, {len(idx)} calls x 7)"
    )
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
            print(
                f"{name}: fell={rec.fell}, {len(steps)} steps, walking speed {speed:.3f} m/s, final error "
                f"{err * 100:.1f} cm, "
                f"base z min {rec.base[:, 2].min():.3f} m, tilt max {np.degrees(rec.tilt.max()):.2f} deg, "
                f"ZMP inside {100 * rec.zmp_inside_fraction():.2f} % of {ss.sum()} SS samples "
                f"(median margin {np.median(rec.zmp_margin[ss]) * 1e3:.1f} mm), sim {rec.t[-1]:.1f} s in {wall:.1f} "
                "s wall"
            )


if __name__ == "__main__":
    main()
