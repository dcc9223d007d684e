"""How large a push the walking biped can survive at best: an LIPM capturability bound (issue 10, push recovery).

The push test (src/urts_motion/test/test_walking_pybullet.py) pushes the pelvis during the fifth step of a 1.2 m
walk, at four phases of that step, forward, backward, left and right, 6 N s over 0.1 s. This bench asks what any
controller could do with the robot's feet and gait, in the 3D-LIPM of the pattern (paper eq. (6), z_c of
``WalkingModel``), one axis at a time: the DCM error e = xi - xi_ref obeys

    e' = omega (e - dp) + F(t) / (m omega),

where dp is the centre of pressure's offset from the pattern's ZMP reference. The best any controller can do
against a push in direction s is bang-bang: the centre of pressure on the support polygon's edge farthest along
s all the time (Koolen et al., "Capturability-based analysis and control of legged locomotion, Part 1",
IJRR 2012), and, with stepping, every landing after the push moved along s as far as the footstep planner's
rules allow beside the foot it leaves from (``footsteps.step_is_safe`` and ``within_stride``: no sole overlap,
the legs' reach), with the step times kept (as ``core/step_adjustment.py`` keeps them). The push is survived when
e comes back to 0; the largest such impulse is found by bisection. It is an upper bound: the full sole is
usable, a landing may be decided at any time, the legs' kinematics and the servos' lag are not modelled.

    ./urts exec python bench/motion/capturability.py [--walk 1.2] [--step 4] [--push-duration 0.1]
        [--sole-margin 0.01] [--plot docs/img/motion/capturability.png]

Prints, per direction and phase, the bound with the centre of pressure only (the test's stabilized walk keeps
its footholds) and with stepping, beside the test's 6 N s.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from push_recovery import DIRECTIONS, PHASES  # the pushes this bound is for (bench/motion, beside this file)

from urts_common.robots import GRAVITY

#: N s, the push test's impulse (test_walking_pybullet.PUSH_IMPULSE)
TEST_IMPULSE = 6.0


def axis_and_sign(direction: str) -> tuple[int, float]:
    """A push direction of push_recovery.DIRECTIONS (a unit vector along x or y) as (axis, sign)."""
    unit = np.asarray(DIRECTIONS[direction], float)
    axis = int(np.argmax(np.abs(unit)))
    return axis, float(np.sign(unit[axis]))


def support_edges(feet, axis: int, sign: float, robot, margin: float = 0.0) -> float:
    """The support polygon's extent along ``sign`` on ``axis``: the farthest sole edge of the feet on the ground,
    ``margin`` inside it."""
    from urts_motion.core.footsteps import sole_corners

    return max(float((sign * sole_corners(f, robot)[:, axis]).max()) for f in feet) - margin


def farthest_landing(stance, planned, axis: int, sign: float, params, robot, ground, most: float = 0.3):
    """``planned`` moved along ``sign`` on ``axis`` as far as the footstep rules allow beside ``stance`` (1 mm
    resolution); the planned landing itself when no move fits."""
    from urts_motion.core.footsteps import make_foothold, step_is_safe, within_stride

    best = planned
    for shift in np.arange(0.001, most, 0.001):
        xy = planned.position[:2].copy()
        xy[axis] += sign * shift
        foot = make_foothold(planned.side, xy, planned.yaw, planned.path_s, ground)
        if not (step_is_safe(stance, foot, params, robot) and within_stride(stance, foot, params, robot)):
            break
        best = foot
    return best


def survives(pattern, model, step_index, phase, axis, sign, impulse, duration, stepping, margin=0.0) -> bool:
    """Whether the bang-bang controller brings the DCM error of a push back to 0 (module docstring)."""
    robot, params, ground = model.robot, model.params.footsteps, model.ground
    steps = pattern.timeline.steps
    step = steps[step_index]
    t_push = step.t_start + phase * (step.t_land - step.t_start)
    omega = np.sqrt(GRAVITY / model.com_height)
    mass = model.mass.params.total_mass
    force = impulse / duration
    landed = {}  # step index -> the landing moved by the stepping

    def foot_of(i, which):
        """Step i's foot ``which`` where it is: a stance or lifting foot is where the last step of its side put it."""
        original = getattr(steps[i], which)
        if which == "swing_to":
            return landed.get(i, original)
        earlier = [j for j in range(i) if steps[j].swing_to.side == original.side]
        return landed.get(earlier[-1], original) if earlier else original

    e, dt = 0.0, 0.001
    t = t_push
    end = pattern.t[-1] + 2.0
    while t < end:
        i = next((k for k, s in enumerate(steps) if s.t_start <= t < s.t_land), None)
        if i is None:  # standing on both feet at the end (or before the first step)
            feet = [foot_of(len(steps) - 1, "swing_to"), foot_of(len(steps) - 1, "stance")]
        elif t < steps[i].t_lift:
            feet = [foot_of(i, "stance"), foot_of(i, "swing_from")]
        else:
            if stepping and i not in landed and steps[i].t_land > t_push:
                landed[i] = farthest_landing(foot_of(i, "stance"), steps[i].swing_to, axis, sign, params, robot, ground)
            feet = [foot_of(i, "stance")]
        k = min(pattern.index_at(t), len(pattern.zmp_ref) - 1)
        dp = support_edges(feet, axis, sign, robot, margin) - sign * pattern.zmp_ref[k][axis]
        push = force / (mass * omega) if t < t_push + duration else 0.0
        e += dt * (omega * (e - dp) + push)
        if e <= 0.0 and t >= t_push + duration:
            return True
        if e > 1.0:
            return False
        t += dt
    return False


def largest_survived(pattern, model, step_index, phase, axis, sign, duration, stepping, margin, top=30.0) -> float:
    lo, hi = 0.0, top
    if survives(pattern, model, step_index, phase, axis, sign, hi, duration, stepping, margin):
        return hi
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if survives(pattern, model, step_index, phase, axis, sign, mid, duration, stepping, margin):
            lo = mid
        else:
            hi = mid
    return lo


def main(argv=None) -> int:
    from urts_motion.core.walking import WalkingModel, WalkingParams, plan_walk

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--walk", type=float, default=1.2, help="straight walk, m (the push test's)")
    parser.add_argument("--step", type=int, default=4, help="the pushed step (the test's fifth: 4)")
    parser.add_argument("--push-duration", type=float, default=0.1, help="s over which the impulse is spread")
    parser.add_argument("--max-lateral", type=float, default=None, help="FootstepParams.max_lateral to try, m")
    parser.add_argument(
        "--sole-margin",
        type=float,
        default=0.0,
        help="m of each sole's edge the CoP may not use (the stabilizer: 0.01)",
    )
    parser.add_argument("--plot", type=Path, default=None, help="PNG of the bounds beside the test's impulse")
    args = parser.parse_args(argv)
    params = WalkingParams()
    if args.max_lateral is not None:
        params = replace(params, footsteps=replace(params.footsteps, max_lateral=args.max_lateral))
    model = WalkingModel(params)
    pattern = plan_walk(model, np.array([[0.0, 0.0], [args.walk, 0.0]]))
    step = pattern.timeline.steps[args.step]
    omega = np.sqrt(GRAVITY / model.com_height)
    print(
        f"z_c {model.com_height:.3f} m, omega {omega:.2f} 1/s, mass {model.mass.params.total_mass:.1f} kg; pushed "
        f"step {args.step}: {step.stance.side} foot in stance, {step.swing_to.side} swinging, double support "
        f"{step.t_start:.3f}-{step.t_lift:.3f} s, landing {step.t_land:.3f} s"
    )
    print("\n| direction | phase | CoP only (N s) | CoP + stepping (N s) | the test's 6 N s |\n|---|---|---|---|---|")
    rows = []
    for name in DIRECTIONS:
        axis, sign = axis_and_sign(name)
        for phase in PHASES:
            cop = largest_survived(
                pattern, model, args.step, phase, axis, sign, args.push_duration, False, args.sole_margin
            )
            stepped = largest_survived(
                pattern, model, args.step, phase, axis, sign, args.push_duration, True, args.sole_margin
            )
            verdict = (
                "within both" if cop >= TEST_IMPULSE else ("stepping only" if stepped >= TEST_IMPULSE else "NEITHER")
            )
            print(f"| {name} | {phase:.2f} | {cop:.1f} | {stepped:.1f} | {verdict} |", flush=True)
            rows.append((f"{name}\n{phase:.2f}", cop, stepped))
    if args.plot:
        plot(rows, args.plot, f"{step.stance.side} foot in stance, sole margin {args.sole_margin * 100:g} cm")
    return 0


def plot(rows, path: Path, note: str) -> None:
    """Bars of the two bounds per push, and the test's impulse as a line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(11, 4))
    ax.bar(x - 0.2, [r[1] for r in rows], 0.4, label="centre of pressure only")
    ax.bar(x + 0.2, [r[2] for r in rows], 0.4, label="with stepping")
    ax.axhline(TEST_IMPULSE, color="k", linestyle="--", label=f"the push test's {TEST_IMPULSE:g} N s")
    ax.set_xticks(x, [r[0] for r in rows], fontsize=8)
    ax.set_ylabel("largest impulse survived, N s (LIPM bound)")
    ax.set_title(f"Push test, pushed step: what an ideal controller survives ({note})")
    ax.legend(loc="upper right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"plot: {path}")


if __name__ == "__main__":
    sys.exit(main())
