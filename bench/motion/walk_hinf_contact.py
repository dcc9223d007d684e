"""The walk in pybullet under urts_control's H-infinity FTC with a contact-consistent model.

    ./urts exec python bench/motion/walk_hinf_contact.py [--path straight L] [--period 0.001 0.002 0.01]
        [--weights stiff default] [--duration S]

Joint torques from urts_control's JointTrackingController (FTC mode, feedback
linearization u = M_c(x_e)(r'' + u_fb) + H_c(x_e, x_e'), torques held over the
control period, clipped at the URDF efforts), where M_c, H_c come from
urts_control.core.whole_body.ContactConsistentBipedModel: the floating-base
dynamics with the feet in contact held (one foot in single support; two in
double support, the contact force split to keep each foot's centre of pressure
near its sole centre). Which feet are held, and their shares, come from the
pattern's planned support (``--support planned``) or from pybullet's measured
foot contacts (``--support measured``, a contact sensor); the pelvis orientation
is the simulator's (an IMU's).

Weights (the H-infinity design, core/design.design_gains):
* ``stiff``: src/urts_control/specs/biped_joints.yaml's design (Q1 e 100, int e 10,
  R 0.001: K_P ~ 335 1/s^2; measurement noise 5e-4, observer poles left of -10 1/s);
* ``stiff,r=<R>,beta=<observer decay rate>,noise=<measurement noise>``: the same with those changed
  (r=1e-4: K_P ~ 1000 1/s^2);
* ``default``: the controller node's biped defaults (R 0.1, K_P ~ 35 1/s^2).

Physics 1 kHz, 50 solver iterations, friction 1.0 (test/walking_sim.py).
"""

from __future__ import annotations

import argparse
import dataclasses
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
from urts_control.core.controller import JointTrackingController  # noqa: E402
from urts_control.core.design import check_sampled_loop, design_gains  # noqa: E402
from urts_control.core.whole_body import ContactConsistentBipedModel  # noqa: E402
from urts_motion.core.gait import DOUBLE, LEFT_STANCE  # noqa: E402
from urts_motion.core.walking import WalkingModel, plan_walk  # noqa: E402

PATHS = {"straight": [[0.0, 0.0], [3.0, 0.0]], "L": [[0.0, 0.0], [1.5, 0.0], [1.5, 1.5]]}
MIN_BASE_HEIGHT = 0.25  # test_walking_pybullet.py's threshold (nominal 0.292 m)


def design_for(weights: str):
    from urts_control.core.deployment import ControllerParams, design_spec
    from urts_control.simulate import load_spec

    if weights.startswith("stiff"):
        spec = load_spec(ROOT / "src" / "urts_control" / "specs" / "biped_joints.yaml").design
        for item in weights.split(",")[1:]:  # stiff,r=1e-4,beta=30,noise=1e-4: the same with those changed
            key, value = item.split("=")
            field = {"r": "r", "beta": "observer_decay_rate", "noise": "measurement_noise"}[key]
            value = (float(value),) * spec.n_dof if key == "r" else float(value)
            spec = dataclasses.replace(spec, **{field: value})
    else:
        spec = design_spec("biped", ControllerParams.for_kind("biped"))[0]
    return design_gains(spec)


class PlannedSupportModel(ContactConsistentBipedModel):
    """The contact-consistent model told by the walking pattern which feet are down and how loaded.

    Single support: the stance foot held. Double support: both, the shares from where the planned
    ZMP lies between the two sole centres. ``measured`` takes the feet in contact from pybullet
    instead (set by the harness through ``observe_contacts``) and keeps the planned shares.
    """

    def __init__(self, robot: BipedParams, support: str = "planned", **kwargs):
        super().__init__(robot, **kwargs)
        self.robot = robot
        self.support_source = support
        self.planned_share = (0.5, 0.5)

    def _sole(self, pattern, side, k):
        offset = np.array([self.robot.foot_x_offset, 0.0, -self.robot.ankle_to_sole])
        return (pattern.gait.ankle[side][k] + pattern.gait.foot_rotation[side][k] @ offset)[:2]

    def support_from(self, pattern, t: float) -> None:
        k = int(np.clip(round((t - pattern.t[0]) / pattern.dt), 0, len(pattern.t) - 1))
        support = pattern.gait.support[k]
        if support == DOUBLE:
            left, right = self._sole(pattern, "left", k), self._sole(pattern, "right", k)
            d = left - right
            share = float(np.clip(np.dot(pattern.zmp_ref[k] - right, d) / np.dot(d, d), 0.0, 1.0))
            self.planned_share = (share, 1.0 - share)
        else:
            self.planned_share = (1.0, 0.0) if support == LEFT_STANCE else (0.0, 1.0)
        self.set_support(
            *self.planned_share, contact={"left": self.planned_share[0] > 0, "right": self.planned_share[1] > 0}
        )

    def observe_contacts(self, contact) -> None:
        """Measured foot contacts (left, right): the feet held are those touching, the shares the planned ones."""
        if self.support_source != "measured" or not any(contact):
            return
        left, right = self.planned_share
        if contact[0] and contact[1]:
            self.set_support(left, right, contact={"left": True, "right": True})
        else:
            self.set_support(1.0 if contact[0] else 0.0, 0.0 if contact[0] else 1.0)

    def observe_base(self, orientation) -> None:
        self.set_base_orientation(orientation)


class CopLimitedController:
    """JointTrackingController whose loaded ankles' effort limits follow the sole (``cop_margin`` > 0).

    A loaded foot can only take an ankle moment that keeps its centre of pressure inside the sole:
    |tau_pitch| <= margin * (half sole length, the shorter side) * F_z, |tau_roll| <= margin * half
    width * F_z, with F_z the foot's share of the weight. Each period those bounds (and the URDF
    efforts) become the controller's effort_limit, so its clipping and anti-windup (realized
    feedback into the observer) handle them; the swing foot keeps the URDF efforts. Without it
    the FTC asks the stance ankle for the 50-100 N m a millimetre-scale error times the body's
    inertia gives, and the foot rolls onto its edge at lift-off.
    """

    def __init__(
        self,
        inner: JointTrackingController,
        robot: BipedParams,
        cop_margin: float,
        floor: float = 0.2,
        consistent: bool = False,
    ):
        self.inner, self.model, self.robot = inner, inner.model, robot
        self.consistent = consistent
        self.margin, self.floor = cop_margin, floor
        self.effort = np.array(robot.joint_effort * 2, float)
        self.weight = robot.total_mass * 9.81
        half_length = min(robot.foot_length / 2 - robot.foot_x_offset, robot.foot_length / 2 + robot.foot_x_offset)
        self.arm = np.array([half_length, robot.foot_width / 2])

    def step(self, *args, **kwargs):
        limits = self.effort.copy()
        if self.margin > 0:
            for side, offset in (("left", 0), ("right", 6)):
                if self.model.contact[side]:
                    fz = self.model.share[side] * self.weight
                    limits[offset + 4 : offset + 6] = np.minimum(
                        limits[offset + 4 : offset + 6], self.floor + self.margin * self.arm * fz
                    )
        self.inner.effort_limit = limits
        if self.consistent and all(self.model.contact.values()):  # double support: closed-chain reference
            q, qd, q_ref, qd_ref = args[:4]
            q_ref, qd_ref = self.model.consistent_reference(q, q_ref, qd, qd_ref)
            args = (q, qd, q_ref, qd_ref) + tuple(args[4:])
        return self.inner.step(*args, **kwargs)


def run(
    pattern, points, design, period, robot, label, support="planned", cop_margin=0.0, consistent=False, **model_kwargs
):
    model = PlannedSupportModel(robot, support, **model_kwargs)
    controller = JointTrackingController(model, design, period, robot.joint_effort * 2, "estimated")
    controller = CopLimitedController(controller, robot, cop_margin, consistent=consistent)
    wall = time.perf_counter()
    calls = [0]
    inner_step = controller.step

    def counted(*a, **k):
        calls[0] += 1
        return inner_step(*a, **k)

    controller.step = counted
    try:
        rec = simulate_walk(pattern, robot, physics_hz=1000.0, controller=controller, control_period=period)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:  # NaN state after a divergence
        print(f"{label}: DIVERGED (numerically, {exc}) at t = {pattern.t[0] + calls[0] * period:.2f} s", flush=True)
        model.close()
        return None
    wall = time.perf_counter() - wall
    model.close()
    steps = pattern.timeline.steps
    landed = sum(step.t_land <= rec.t[-1] for step in steps)
    goal = np.array(points[-1])
    error = float(np.linalg.norm(rec.base[-1, :2] - goal))
    walk = (rec.t >= steps[0].t_start) & (rec.t <= steps[-1].t_land)
    travelled = float(np.linalg.norm(rec.base[walk][-1, :2] - rec.base[walk][0, :2])) if walk.any() else 0.0
    duration = min(rec.t[-1], steps[-1].t_land) - steps[0].t_start
    planned_speed = pattern.path.length / (steps[-1].t_land - steps[0].t_start)
    ss = rec.single_support
    inside = rec.zmp_inside_fraction() if ss.any() else float("nan")
    ok = (
        not rec.fell
        and rec.base[:, 2].min() > MIN_BASE_HEIGHT
        and np.degrees(rec.tilt.max()) < 20.0
        and inside >= 0.99
        and error < 0.2
        and planned_speed >= 0.1
    )
    print(
        f"{label}: {'FELL at t = %.2f s' % rec.t[-1] if rec.fell else 'no fall'}; {landed}/{len(steps)} steps landed "
        f"(walk planned {steps[0].t_start:.2f}-{steps[-1].t_land:.2f} s); final error {error:.3f} m; base moved "
        f"{travelled:.2f} m in the walk window ({travelled / max(duration, 1e-9):.3f} m/s, planned "
        f"{planned_speed:.3f} m/s); min base z {rec.base[:, 2].min():.3f} m; max tilt "
        f"{np.degrees(rec.tilt.max()):.1f} deg; "
        f"ZMP inside {100 * inside:.1f} % of {ss.sum()} SS samples; joint error median {np.median(rec.q_error):.4f}, "
        f"max {rec.q_error.max():.3f} rad; {'PASS' if ok else 'not accepted'}; {wall:.0f} s wall",
        flush=True,
    )
    return rec


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--path", nargs="+", default=["straight"], choices=sorted(PATHS))
    ap.add_argument("--period", type=float, nargs="+", default=[0.001], help="control periods (s)")
    ap.add_argument(
        "--weights",
        nargs="+",
        default=["stiff"],
        help="stiff (biped_joints.yaml), stiff,r=..,beta=..,noise=.. (the same, changed), default (the node's)",
    )
    ap.add_argument("--moment-length", type=float, default=0.05)
    ap.add_argument(
        "--consistent",
        type=int,
        nargs="+",
        default=[0],
        choices=[0, 1],
        help="1: in double support, move the joint reference onto the measured closed chain",
    )
    ap.add_argument("--support", nargs="+", default=["measured"], choices=["planned", "measured"])
    ap.add_argument(
        "--cop-margin",
        type=float,
        nargs="+",
        default=[0.7],
        help="loaded ankles' effort limit as a fraction of the sole's CoP bound (0: URDF efforts only)",
    )
    ap.add_argument("--duration", type=float, default=None, help="cut the pattern (s, for quick checks)")
    args = ap.parse_args()
    robot = BipedParams()
    walking = WalkingModel()
    for weights in args.weights:
        started = time.perf_counter()
        design = design_for(weights)
        print(
            f"{weights} design: rho {design.rho:.4g}, {'from cache' if design.from_cache else 'synthesised'} in "
            f"{time.perf_counter() - started:.1f} s",
            flush=True,
        )
        for name in args.path:
            points = PATHS[name]
            pattern = plan_walk(walking, points)
            if args.duration is not None:
                pattern = _cut(pattern, args.duration)
            for period in args.period:
                radius = check_sampled_loop(design, period)
                for support in args.support:
                    for margin in args.cop_margin:
                        for consistent in args.consistent:
                            run(
                                pattern,
                                points,
                                design,
                                period,
                                robot,
                                f"{name}, {weights} weights, period {period * 1e3:g} ms (sampled loop radius "
                                f"{radius:.4f}), {support} support, CoP margin {margin:g}, consistent DS reference "
                                f"{bool(consistent)}",
                                support=support,
                                cop_margin=margin,
                                consistent=bool(consistent),
                                moment_length=args.moment_length,
                            )


def _cut(pattern, duration):
    """The pattern up to ``duration`` s (for quick checks; the final error is then meaningless)."""
    k = int(duration / pattern.dt)
    gait = dataclasses.replace(
        pattern.gait,
        t=pattern.gait.t[:k],
        zmp_ref=pattern.gait.zmp_ref[:k],
        ankle={s: v[:k] for s, v in pattern.gait.ankle.items()},
        foot_rotation={s: v[:k] for s, v in pattern.gait.foot_rotation.items()},
        foot_yaw={s: v[:k] for s, v in pattern.gait.foot_yaw.items()},
        support=pattern.gait.support[:k],
        step_index=pattern.gait.step_index[:k],
    )
    return dataclasses.replace(
        pattern,
        t=pattern.t[:k],
        q=pattern.q[:k],
        qd=pattern.qd[:k],
        qdd=pattern.qdd[:k],
        zmp_ref=pattern.zmp_ref[:k],
        pelvis=pattern.pelvis[:k],
        pelvis_yaw=pattern.pelvis_yaw[:k],
        gait=gait,
    )


if __name__ == "__main__":
    main()
