"""The 3 m straight (and L) walk in pybullet with joint torques computed only every control period (ZOH).

    .venv/bin/python bench/motion/walk_torque_zoh.py [--period 0.01 0.005 0.002] [--omega 10 20 30] [--path straight L]

The law is urts_motion.core.joint_servo.JointServo (PD with gains M_s omega^2,
2 zeta omega M_s plus the fixed-base inverse dynamics of urts_control's
BipedModel and the stance legs' share of the weight as feedforward), held
over the period's 1 ms physics steps, as the controller node drives the sim
bridge. Same pattern (urts_motion.core.walking) and harness
(test/walking_sim.py) as the position-motor PD walks of bench/motion/run.py.
Prints, per path, period and bandwidth, whether and when it fell and the
harness's walking figures.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
for pkg in ("urts_common", "urts_motion", "urts_control"):
    sys.path.insert(0, str(ROOT / "src" / pkg))
sys.path.insert(0, str(ROOT / "src" / "urts_motion" / "test"))

from walking_sim import simulate_walk  # noqa: E402

from urts_common.robots import BipedParams  # noqa: E402
from urts_control.core.agents import BipedModel  # noqa: E402
from urts_motion.core.joint_servo import JointServo, ServoGains  # noqa: E402
from urts_motion.core.walking import WalkingModel, plan_walk  # noqa: E402

PATHS = {"straight": [[0.0, 0.0], [3.0, 0.0]], "L": [[0.0, 0.0], [1.5, 0.0], [1.5, 1.5]]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--period", type=float, nargs="+", default=[0.01, 0.005, 0.002], help="control periods (s)")
    ap.add_argument("--omega", type=float, nargs="+", default=[10.0, 20.0, 30.0], help="servo bandwidths (rad/s)")
    ap.add_argument("--zeta", type=float, default=1.0)
    ap.add_argument("--path", nargs="+", default=["straight"], choices=sorted(PATHS))
    args = ap.parse_args()
    robot = BipedParams()
    model = WalkingModel()
    fixed_base = BipedModel(robot)
    for name in args.path:
        points = PATHS[name]
        pattern = plan_walk(model, points)
        steps = pattern.timeline.steps
        speed = pattern.path.length / (steps[-1].t_land - steps[0].t_start)
        for period in args.period:
            for omega in args.omega:
                servo = JointServo(
                    fixed_base, period, robot, ServoGains(kappa=omega * period, omega_max=np.inf, zeta=args.zeta)
                )
                wall = time.perf_counter()
                rec = simulate_walk(pattern, robot, physics_hz=1000.0, servo=servo, control_period=period)
                wall = time.perf_counter() - wall
                landed = sum(step.t_land <= rec.t[-1] for step in steps)
                error = float(np.linalg.norm(rec.base[-1, :2] - np.array(points[-1])))
                ss = rec.single_support
                print(
                    f"{name}, period {period * 1e3:g} ms, omega {omega:g} rad/s (omega T {omega * period:.2f}): "
                    f"{'FELL at t = %.2f s' % rec.t[-1] if rec.fell else 'walked'} (walk planned "
                    f"{steps[0].t_start:.1f}-"
                    f"{steps[-1].t_land:.1f} s, planned speed {speed:.3f} m/s), {landed}/{len(steps)} steps landed, "
                    f"final error {error * 100:.1f} cm, min base z {rec.base[:, 2].min():.3f} m, max tilt "
                    f"{np.degrees(rec.tilt.max()):.1f} deg, ZMP inside {100 * rec.zmp_inside_fraction():.1f} % of "
                    f"{ss.sum()} SS samples, joint error median {np.median(rec.q_error):.3f} rad, {wall:.0f} s wall",
                    flush=True,
                )


if __name__ == "__main__":
    main()
