"""Push recovery of the walking biped in pybullet, with and without the balance stabilizer (issue 10).

A 1.2 m straight walk (the pattern of test_walking_pybullet.py's push test) is pushed on the pelvis during
its fifth step, at four phases of that step (0, 0.25, 0.5, 0.75 of the way from its double support's start
to its landing), forward, backward, left and right, at each impulse given (N s, spread over 0.1 s). The
joints are closed as in the integrated run: pybullet's position servos with urts_control's H-infinity FTC
as their outer loop, on the stabilized reference with step adjustment (``stepping``), without it
(``stabilized``) or on the pattern itself (``open_loop``).

    ./urts exec python bench/motion/push_recovery.py --impulses 3 4 5 6 [--configs stepping,stabilized,open_loop]
        [--directions forward,backward,left,right] [--variants nominal,gains_x0.8,mass_x1.1]
        [--stabilizer FIELD=VALUE ...]

``--stabilizer`` changes fields of urts_motion.core.stabilizer.StabilizerParams for a sweep (e.g.
``dcm_gain=5.5``); ``--variants`` repeats every push with the FTC gains or the simulated robot's masses scaled
(the margin variants of test_walking_pybullet.py).

Prints one line per push (fell or not, max tilt) and, per configuration and direction, the largest impulse
survived at all four phases. Every push is a fresh pybullet world; about 5 s wall each.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "src" / "urts_motion" / "test"))

from walking_sim import Push, hinf_outer_loop_walk, parse_variant, perturbed, servo_ftc_design  # noqa: E402

DIRECTIONS = {"forward": (1.0, 0.0), "backward": (-1.0, 0.0), "left": (0.0, 1.0), "right": (0.0, -1.0)}
PHASES = (0.0, 0.25, 0.5, 0.75)


CONFIGS = ("stepping", "stabilized", "open_loop")


def pushed_walk(
    model,
    pattern,
    design,
    config: str,
    impulse: float,
    direction: str,
    phase: float,
    stabilizer_params=None,
    variant: str = "nominal",
):
    design, robot = perturbed(design, variant)
    step = pattern.timeline.steps[4]
    push = Push(step.t_start + phase * (step.t_land - step.t_start), tuple(impulse * np.array(DIRECTIONS[direction])))
    stabilized, stepping = config != "open_loop", config == "stepping"
    record, _ = hinf_outer_loop_walk(model, design, pattern, robot, (push,), stabilized, stepping, stabilizer_params)
    return record


def main(argv=None) -> int:
    from urts_motion.core.walking import WalkingModel, plan_walk

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--impulses", type=float, nargs="+", default=[3.0, 4.0, 5.0, 6.0])
    parser.add_argument("--configs", default=",".join(CONFIGS))
    parser.add_argument("--directions", default=",".join(DIRECTIONS))
    parser.add_argument(
        "--variants",
        default="nominal",
        help="comma-separated margin variants: nominal, gains_xS (FTC gains times S), mass_xS (robot masses times S)",
    )
    parser.add_argument(
        "--stabilizer",
        nargs="*",
        default=[],
        metavar="FIELD=VALUE",
        help="StabilizerParams fields to change, e.g. dcm_gain=5.5",
    )
    args = parser.parse_args(argv)
    from dataclasses import fields, replace

    from urts_motion.core.stabilizer import StabilizerParams

    changes = dict(item.split("=", 1) for item in args.stabilizer if "=" in item)
    unknown = sorted(set(changes) - {f.name for f in fields(StabilizerParams)})
    if unknown or len(changes) != len(args.stabilizer):
        parser.error(f"--stabilizer takes FIELD=VALUE of StabilizerParams; not one: {unknown or args.stabilizer}")
    stabilizer_params = replace(StabilizerParams(), **{k: float(v) for k, v in changes.items()})
    variants, configs, directions = args.variants.split(","), args.configs.split(","), args.directions.split(",")
    for variant in variants:
        try:
            parse_variant(variant)
        except ValueError as error:
            parser.error(f"--variants: {error}")
    model = WalkingModel()
    pattern = plan_walk(model, np.array([[0.0, 0.0], [1.2, 0.0]]))
    design = servo_ftc_design(Path(tempfile.gettempdir()) / "urts_push_gains")
    survived, falls_of = {}, {}
    for variant in variants:
        for config in configs:
            for direction in directions:
                for impulse in sorted(args.impulses):
                    falls = 0
                    for phase in PHASES:
                        rec = pushed_walk(
                            model, pattern, design, config, impulse, direction, phase, stabilizer_params, variant
                        )
                        falls += rec.fell
                        print(
                            f"{variant:10s} {config:10s} {direction:8s} {impulse:4.1f} N s phase {phase:.2f}: "
                            f"{'FELL' if rec.fell else 'up  '} max tilt {np.degrees(rec.tilt.max()):5.1f} deg",
                            flush=True,
                        )
                    falls_of[variant, config] = falls_of.get((variant, config), 0) + falls
                    if falls == 0:
                        survived[variant, config, direction] = impulse
    print("\nlargest impulse survived at all four phases (N s; '-' none of those tried), and the falls of all pushes:")
    pushes = len(directions) * len(args.impulses) * len(PHASES)
    for variant in variants:
        for config in configs:
            row = ", ".join(f"{d} {survived.get((variant, config, d), '-')}" for d in directions)
            print(f"  {variant} {config}: {row}; {falls_of[variant, config]} falls of {pushes}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
