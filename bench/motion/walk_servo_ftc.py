"""The 3 m straight and the L walk in pybullet under the H-infinity FTC as the outer loop of the joint servos.

    ./urts exec python bench/motion/walk_servo_ftc.py [--period 0.01] [--weights node stiff] [--mode ftc baseline servo]

Joints keep pybullet's position servos (the walking harness's implicit motors,
1 kHz physics); their targets are the walking reference plus the correction of
urts_control.core.servo_outer_loop.ServoOuterLoop, recomputed every control
period (``servo`` = no outer loop, the targets are the reference). Prints, per
path and configuration, the acceptance figures of issue 4: fell or not, min
base height, max tilt, ZMP inside the support polygon (single support),
final error, planned speed and the joint tracking error.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
for pkg in ("urts_common", "urts_motion", "urts_control"):
    sys.path.insert(0, str(ROOT / "src" / pkg))
sys.path.insert(0, str(ROOT / "src" / "urts_motion" / "test"))

from walking_sim import simulate_walk  # noqa: E402

from urts_control.core.deployment import ControllerParams, design_spec  # noqa: E402
from urts_control.core.design import DesignSpec, check_sampled_loop, design_gains  # noqa: E402
from urts_control.core.servo_outer_loop import ServoOuterLoop  # noqa: E402
from urts_motion.core.walking import WalkingModel, plan_walk  # noqa: E402

PATHS = {"straight_3m": [[0.0, 0.0], [3.0, 0.0]], "L_90deg": [[0.0, 0.0], [1.5, 0.0], [1.5, 1.5]]}
WEIGHTS = {  # node: the controller node's biped defaults; stiff: specs/biped_joints.yaml's
    "node": {},
    "stiff": {"r": 0.001, "measurement_noise": 5e-4, "observer_decay_rate": 10.0},
    # y = [int e, e] only: the servoed joints' measured velocities jump at every contact
    "node_noqd": {"C0": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))},
    "soft_noqd": {"C0": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)), "measurement_noise": 0.05},
}


def design_for(mode: str, weights: str) -> DesignSpec:
    spec, _ = design_spec("biped", ControllerParams.for_kind("biped", mode=mode))
    extra = dict(WEIGHTS[weights])
    if "r" in extra:
        extra["r"] = (extra["r"],) * spec.n_dof
    return replace(spec, **extra)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--period", type=float, nargs="+", default=[0.01])
    ap.add_argument("--weights", nargs="+", default=["node"], choices=sorted(WEIGHTS))
    ap.add_argument("--mode", nargs="+", default=["ftc", "baseline", "servo"], choices=["ftc", "baseline", "servo"])
    ap.add_argument("--paths", nargs="+", default=sorted(PATHS), choices=sorted(PATHS))
    args = ap.parse_args()
    model = WalkingModel()
    for name in args.paths:
        path = np.array(PATHS[name])
        pattern = plan_walk(model, path)
        steps = pattern.timeline.steps
        speed = pattern.path.length / (steps[-1].t_land - steps[0].t_start)
        for mode in args.mode:
            for weights in ["-"] if mode == "servo" else args.weights:
                for period in args.period:
                    loop = None
                    if mode != "servo":
                        design = design_gains(design_for(mode, weights))
                        check_sampled_loop(design, period)
                        loop = ServoOuterLoop(design, period)
                    started = time.perf_counter()
                    rec = simulate_walk(
                        pattern, physics_hz=1000.0, implicit=True, outer_loop=loop, control_period=period
                    )
                    error = float(np.linalg.norm(rec.base[-1, :2] - path[-1]))
                    ss = rec.single_support
                    print(
                        f"{name:11s} {mode:8s} {weights:5s} {period * 1e3:4.0f} ms: "
                        f"{'FELL at %.2f s' % rec.t[-1] if rec.fell else 'walked'}; min base z "
                        f"{rec.base[:, 2].min():.3f} m, "
                        f"max tilt {np.degrees(rec.tilt.max()):.1f} deg, ZMP inside "
                        f"{100 * rec.zmp_inside_fraction():.2f} % of "
                        f"{ss.sum()} SS samples, final error {100 * error:.1f} cm, planned speed {speed:.3f} m/s, "
                        f"joint error median {np.median(rec.q_error) * 1e3:.1f} mrad / p95 "
                        f"{np.percentile(rec.q_error, 95) * 1e3:.1f} mrad ({time.perf_counter() - started:.0f} s)",
                        flush=True,
                    )


if __name__ == "__main__":
    main()
