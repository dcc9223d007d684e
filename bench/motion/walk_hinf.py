"""Stretch experiment: the 3 m straight walk in pybullet under urts_control's JointTrackingController.

    .venv/bin/python bench/motion/walk_hinf.py [--period 0.001 0.01]

Torque control: the H-infinity FTC law (the controller node's biped design,
default weights) with feedback linearization, the dynamics from pybullet.
Two models for the feedback linearization:

* ``fixed-base``: urts_control's BipedModel as it is (pelvis held), what the
  controller node uses;
* ``support-aware``: walking_sim.SupportAwareBipedModel, the same plus the
  body weight and its point-mass inertia on the stance leg(s), split by the
  planned ZMP (a rough model written for this experiment).

Prints, per model and control period, whether and when the robot fell and
what it did until then. The first run synthesises the 12-DOF design
(~45 s here); later runs take it from the gain cache.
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

from walking_sim import SupportAwareBipedModel, simulate_walk  # noqa: E402

from urts_common.robots import BipedParams  # noqa: E402
from urts_control.core.agents import BipedModel  # noqa: E402
from urts_control.core.controller import JointTrackingController  # noqa: E402
from urts_control.core.deployment import ControllerParams, design_spec  # noqa: E402
from urts_control.core.design import check_sampled_loop, design_gains  # noqa: E402
from urts_motion.core.walking import WalkingModel, plan_walk  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--period", type=float, nargs="+", default=[0.001, 0.01], help="control periods (s)")
    args = ap.parse_args()
    values = ControllerParams.for_kind("biped")
    spec, _ = design_spec("biped", values)
    started = time.perf_counter()
    design = design_gains(spec)
    print(
        f"biped design: rho {design.rho:.4g}, {'from cache' if design.from_cache else 'synthesised'} in "
        f"{time.perf_counter() - started:.1f} s"
    )
    robot = BipedParams()
    model = WalkingModel()
    path = [[0.0, 0.0], [3.0, 0.0]]
    pattern = plan_walk(model, path)
    steps = pattern.timeline.steps
    for period in args.period:
        radius = check_sampled_loop(design, period)
        for name, make in (("fixed-base", BipedModel), ("support-aware", SupportAwareBipedModel)):
            controller = JointTrackingController(
                make(robot), design, period, robot.joint_effort * 2, values.feedforward
            )
            rec = simulate_walk(pattern, robot, physics_hz=1000.0, controller=controller, control_period=period)
            landed = sum(step.t_land <= rec.t[-1] for step in steps)
            ss = rec.single_support
            big = np.flatnonzero(rec.q_error > 0.1)
            print(
                f"period {period * 1e3:g} ms (sampled loop radius {radius:.4f}), {name} model: "
                f"{'fell at t = %.2f s' % rec.t[-1] if rec.fell else 'did not fall'} (walk planned "
                f"{steps[0].t_start:.1f}-{steps[-1].t_land:.1f} s), {landed} of {len(steps)} steps landed, base x "
                f"{rec.base[-1, 0]:.3f} m, min base z {rec.base[:, 2].min():.3f} m, max tilt "
                f"{np.degrees(rec.tilt.max()):.1f} deg, ZMP inside "
                f"{100 * rec.zmp_inside_fraction() if ss.any() else float('nan'):.1f} % of {ss.sum()} SS samples, "
                f"joint error median {np.median(rec.q_error):.3f} rad, first > 0.1 rad at "
                f"{rec.t[big[0]] if len(big) else float('nan'):.2f} s"
            )


if __name__ == "__main__":
    main()
