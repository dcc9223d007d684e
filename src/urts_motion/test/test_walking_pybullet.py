"""Closed-loop walking in pybullet (1 kHz physics): open loop under the joints' position servos, and the
integrated structure -- the balance stabilizer (core.stabilizer) on the reference with urts_control's
H-infinity FTC as the servos' outer loop (core.servo_outer_loop), every 10 ms -- with margin: the FTC
gains scaled by 0.8 and 1.2 and the simulated robot 10 % lighter and heavier than the model, and the design
solved by a second SDP solver: SDPA's gains (verified like CLARABEL's, rho 0.4395 vs 0.4402;
urts_control/test/test_second_solver.py) walk the straight path (SCS reaches only "optimal_inaccurate" on this
design's observer LMI; docs/control.md, "Solver").

Thresholds: base (pelvis) height stays above 0.25 m
(nominal 0.292 m), tilt under 20 deg, measured ZMP inside the support polygon
for >= 99 % of single-support samples, final error < 0.2 m, a steady
speed >= 0.24 m/s on a straight path and >= 0.19 m/s over a whole walk
with a corner.
"""

import numpy as np
import pytest
from walking_sim import Push, hinf_outer_loop_walk, perturbed, servo_ftc_design, simulate_walk

from urts_common.robots import BipedParams
from urts_motion.core.walking import plan_walk

MIN_BASE_HEIGHT = 0.25
#: m/s: steady on a straight path (middle half of the steps), and over a whole walk with a corner: issue 10's
#: 0.30 and 0.20. The default 0.11 m / 0.36 s gait gives 0.305 and 0.234 (the 0.09 m gait before session 8:
#: 0.250 and 0.202).
MIN_STEADY_SPEED = 0.30
MIN_CURVED_SPEED = 0.20
PATHS = {
    "straight_3m": [[0.0, 0.0], [3.0, 0.0]],
    "L_90deg": [[0.0, 0.0], [1.5, 0.0], [1.5, 1.5]],
}


@pytest.fixture(scope="module")
def design(tmp_path_factory):
    return servo_ftc_design(tmp_path_factory.mktemp("gains"))


@pytest.fixture(scope="module")
def second_solver_design(tmp_path_factory):
    """The same design solved by SDPA instead of CLARABEL (urts_control/test/test_second_solver.py verifies it)."""
    design = servo_ftc_design(tmp_path_factory.mktemp("gains_sdpa"), solver="SDPA")
    assert design.solver == "SDPA"  # no fallback to another solver
    return design


def steady_speed(rec, pattern) -> float:
    """Pelvis speed (m/s) over the middle half of a straight walk's steps: its displacement over the time (the
    sway from side to side left out)."""
    steps = pattern.timeline.steps
    a, b = steps[len(steps) // 4].t_start, steps[3 * len(steps) // 4].t_start
    inside = (rec.t >= a) & (rec.t <= b)
    xy = rec.base[inside, :2]
    return float(np.linalg.norm(xy[-1] - xy[0]) / (b - a))


def assert_walked(rec, pattern, path, walking_model, label):
    steps = pattern.timeline.steps
    speed = pattern.path.length / (steps[-1].t_land - steps[0].t_start)
    error = float(np.linalg.norm(rec.base[-1, :2] - path[-1]))
    inside = rec.zmp_inside_fraction()
    steady = steady_speed(rec, pattern)
    print(
        f"{label}: speed {speed:.3f} m/s (steady {steady:.3f}), final error {error * 100:.1f} cm, min base z "
        f"{rec.base[:, 2].min():.3f} m, "
        f"max tilt {np.degrees(rec.tilt.max()):.2f} deg, ZMP inside {100 * inside:.2f} % of "
        f"{rec.single_support.sum()} SS samples"
    )
    assert not rec.fell
    assert rec.base[:, 2].min() > MIN_BASE_HEIGHT
    assert np.degrees(rec.tilt.max()) < 20.0
    assert rec.single_support.sum() > 0.5 * len(steps) * walking_model.params.gait.single_support * 1000
    assert inside >= 0.99
    assert error < 0.2
    if len(path) == 2:
        assert steady >= MIN_STEADY_SPEED, f"steady speed {steady:.3f} m/s on a straight path"
    else:
        assert speed >= MIN_CURVED_SPEED, f"speed {speed:.3f} m/s on a path with a corner"


def assert_stood(rec, label: str, max_tilt_deg: float) -> None:
    """Prints ``label`` with the walk's height, tilt and ZMP figures, and holds it to have stayed up: not fallen,
    the pelvis above MIN_BASE_HEIGHT, tilted less than ``max_tilt_deg``, the ZMP inside for 99 % of the walk."""
    print(
        f"{label}, min base z {rec.base[:, 2].min():.3f} m, max tilt {np.degrees(rec.tilt.max()):.2f} deg, "
        f"ZMP inside {100 * rec.zmp_inside_fraction():.2f} %"
    )
    assert not rec.fell
    assert rec.base[:, 2].min() > MIN_BASE_HEIGHT and np.degrees(rec.tilt.max()) < max_tilt_deg
    assert rec.zmp_inside_fraction() >= 0.99


def stabilized_hinf_walk(walking_model, design, pattern, robot=BipedParams()):
    """The integrated structure's walk (stabilizer + H-infinity outer loop), without step adjustment."""
    return hinf_outer_loop_walk(walking_model, design, pattern, robot)[0]


@pytest.mark.parametrize("name", sorted(PATHS))
def test_biped_walks_the_path_open_loop_under_its_servos(walking_model, name):
    path = np.array(PATHS[name])
    pattern = plan_walk(walking_model, path)
    assert pattern.ik.ok, pattern.ik.problems()
    rec = simulate_walk(pattern, physics_hz=1000.0, implicit=True)
    assert_walked(rec, pattern, path, walking_model, f"{name} (servos, open loop)")


@pytest.mark.parametrize("variant", ["nominal", "gains_x0.8", "gains_x1.2", "mass_x0.9", "mass_x1.1"])
@pytest.mark.parametrize("name", sorted(PATHS))
def test_biped_walks_the_path_stabilized_under_the_hinf_outer_loop_with_margin(walking_model, design, name, variant):
    path = np.array(PATHS[name])
    pattern = plan_walk(walking_model, path)
    design, robot = perturbed(design, variant)
    rec = stabilized_hinf_walk(walking_model, design, pattern, robot)
    assert_walked(rec, pattern, path, walking_model, f"{name} (stabilized, H-infinity outer loop, {variant})")


def test_biped_walks_straight_stabilized_under_the_hinf_outer_loop_with_the_second_solvers_gains(
    walking_model, second_solver_design
):
    path = np.array(PATHS["straight_3m"])
    pattern = plan_walk(walking_model, path)
    rec = stabilized_hinf_walk(walking_model, second_solver_design, pattern)
    assert_walked(
        rec,
        pattern,
        path,
        walking_model,
        f"straight_3m (stabilized, H-infinity outer loop, SDPA gains: rho {second_solver_design.rho:.4f})",
    )


@pytest.mark.parametrize("degrees", [90, 120])
def test_biped_turns_on_the_spot_then_walks_when_the_path_starts_sideways(walking_model, design, degrees):
    """The behaviour layer hands a walk that leaves up to 120 deg off the robot's heading to the motion planner
    (no TURNING segment), and the walk turns in its first steps; under the integrated structure (open loop, with
    0.11 m steps and a start shortened to 0.5 s, it fell or not as the start's timing changed by 50 ms:
    docs/motion.md)."""
    from urts_motion.core.walking import standing_feet

    heading = np.radians(degrees)
    path = np.array([[0.0, 0.0], [1.2 * np.cos(heading), 1.2 * np.sin(heading)]])  # the robot faces +x
    feet = standing_feet(path[0], 0.0, walking_model.params.footsteps.foot_spacing)
    pattern = plan_walk(walking_model, path, start_feet=feet)
    assert pattern.ik.ok, pattern.ik.problems()
    rec = stabilized_hinf_walk(walking_model, design, pattern)
    error = float(np.linalg.norm(rec.base[-1, :2] - path[-1]))
    assert_stood(rec, f"start {degrees} deg off: final error {error * 100:.1f} cm", max_tilt_deg=20.0)
    assert error < 0.2
    assert abs(pattern.footholds[-1].yaw - heading) < 0.05  # it ends facing along the path


@pytest.mark.parametrize("change", ["same_path", "stop"])
def test_a_walk_spliced_mid_step_keeps_walking_in_pybullet(walking_model, design, change):
    """replan_walk along the very same path, or stop_walk, mid-step (5.0 and 5.21 s) of the 3 m walk, under the
    integrated structure. The same-path replan used to fall within 2 s: the dynamics filter put the final pass's
    kept samples in front of an earlier pass's links, and the finite differences spiked at the splice; the
    spliced joint accelerations are held to the unspliced walk's. (Played open loop, a walk spliced at 5.21 s
    fell 5 s later, at its last steps, on an AVX-512 CPU and not on others: docs/decisions.md, session 14.)"""
    from urts_motion.core.walking import replan_walk, stop_walk

    path = np.array(PATHS["straight_3m"])
    walk = plan_walk(walking_model, path)
    for at in (5.0, 5.21):
        if change == "same_path":
            spliced = replan_walk(walking_model, walk, path, at)
        else:
            spliced = stop_walk(walking_model, walk, at)
            assert spliced.t[-1] < 8.0 < walk.t[-1]  # standing within a few steps
        assert spliced.ik.ok, spliced.ik.problems()
        assert np.abs(spliced.qdd).max() <= 1.2 * np.abs(walk.qdd).max()  # no spike at the splice
        rec = stabilized_hinf_walk(walking_model, design, spliced)
        assert_stood(rec, f"{change} at {at} s: final x {rec.base[-1, 0]:.3f} m", max_tilt_deg=5.0)
        if change == "same_path":
            assert np.linalg.norm(rec.base[-1, :2] - path[-1]) < 0.2


def test_a_walk_spliced_onto_a_turned_path_keeps_walking_in_pybullet(walking_model, design):
    """A 4 m walk spliced at 4.1 s onto a path turned by 30 deg that starts where the pelvis was 0.5 s earlier
    (a behaviour's new segment from its odometry). It fell before FootstepParams.max_lateral: a foot stepped out
    0.166 m beside the other and the trailing ankle went out of reach (docs/motion.md, "Drift correction")."""
    from urts_motion.core.walking import replan_walk

    walk = plan_walk(walking_model, np.array([[0.0, 0.0], [4.0, 0.0]]))
    here = walk.pelvis[walk.index_at(3.6), :2]
    turned = np.array([here, here + 2.5 * np.array([np.cos(np.radians(30)), np.sin(np.radians(30))])])
    spliced = replan_walk(walking_model, walk, turned, 4.1)
    assert spliced.ik.ok, spliced.ik.problems()
    rec = stabilized_hinf_walk(walking_model, design, spliced)
    error = float(np.linalg.norm(rec.base[-1, :2] - turned[-1]))
    print(f"30 deg splice: final error {error * 100:.1f} cm, max tilt {np.degrees(rec.tilt.max()):.2f} deg")
    assert not rec.fell and np.degrees(rec.tilt.max()) < 5.0
    assert error < 0.2


#: Push recovery: 6 N s on the pelvis, about 0.26 m/s on the 23 kg robot, spread over 0.1 s.
PUSH_IMPULSE = 6.0
PUSH_DIRECTIONS = {"forward": (1.0, 0.0), "backward": (-1.0, 0.0), "left": (0.0, 1.0), "right": (0.0, -1.0)}
PUSH_PHASES = (0.0, 0.25, 0.5, 0.75)  # of the pushed step, from its double support's start to its landing
#: Falls needed without the stabilizer, of the 16 pushes (the pushes are not too soft). With it and its step
#: adjustment, the integrated run's law, none is allowed: 0 of 80 over the nominal robot and the margin variants
#: (FTC gains x0.8/x1.2, masses x0.9/x1.1; docs/motion.md, "Step adjustment in the mission"), where the stabilizer
#: alone fell 3 of 80.
MIN_FALLS_OPEN_LOOP = 6


def pushed_walks(walking_model, design, config, variant="nominal", pushes=None):
    """(direction, phase, WalkRecord) of a 1.2 m walk pushed during its fifth step: ``config`` "integrated" (the
    stabilizer with step adjustment, the move applied one control period after its decision as in the integrated
    run) or "open_loop" (the H-infinity outer loop on the pattern itself); ``variant`` walking_sim.perturbed's;
    ``pushes`` (direction, phase) pairs, by default every direction at every phase."""
    design, robot = perturbed(design, variant)
    path = np.array([[0.0, 0.0], [1.2, 0.0]])
    pattern = plan_walk(walking_model, path)
    step = pattern.timeline.steps[4]
    integrated = config == "integrated"
    for direction, phase in pushes or [(d, phase) for d in PUSH_DIRECTIONS for phase in PUSH_PHASES]:
        unit = np.array(PUSH_DIRECTIONS[direction])
        push = Push(step.t_start + phase * (step.t_land - step.t_start), tuple(PUSH_IMPULSE * unit))
        rec, _ = hinf_outer_loop_walk(
            walking_model, design, pattern, robot, (push,), stabilized=integrated, stepping=integrated
        )
        yield direction, phase, rec


@pytest.mark.heavy
@pytest.mark.parametrize("config", ["integrated", "open_loop"])
def test_pushes_during_walking_fell_the_robot_only_without_the_stabilizer(walking_model, design, config):
    """The integrated structure (stabilizer with step adjustment + H-infinity outer loop) against the outer loop
    alone, under the same 16 pushes of 6 N s: forward, backward and sideways at four phases of a step."""
    falls = []
    for direction, phase, rec in pushed_walks(walking_model, design, config):
        print(
            f"{config}, {PUSH_IMPULSE} N s {direction} at phase {phase}: {'FELL' if rec.fell else 'up'}, "
            f"max tilt {np.degrees(rec.tilt.max()):.1f} deg"
        )
        if rec.fell:
            falls.append((direction, phase))
        if config == "open_loop" and len(falls) >= MIN_FALLS_OPEN_LOOP:
            break  # enough to show the pushes are not too soft
    print(f"{config}: {len(falls)} falls {falls}")
    if config == "integrated":
        assert falls == []
    else:
        assert len(falls) >= MIN_FALLS_OPEN_LOOP, falls


#: The pushes of 6 N s that the stabilizer without step adjustment lost on a margin variant (session 20), and the
#: variant (the whole 16 x 4 variants is the bench's: 0 falls of 64, docs/BENCHMARKS.md, "Session 21").
MARGIN_PUSHES = {"mass_x0.9": [("backward", 0.5), ("right", 0.75)], "gains_x1.2": [("left", 0.75)]}


@pytest.mark.parametrize("variant", sorted(MARGIN_PUSHES))
def test_the_pushes_the_stabilizer_alone_lost_on_the_margin_variants_are_survived(walking_model, design, variant):
    walks = pushed_walks(walking_model, design, "integrated", variant, MARGIN_PUSHES[variant])
    falls = [(direction, phase) for direction, phase, rec in walks if rec.fell]
    assert falls == []


def test_step_adjustment_moves_landings_after_a_push_and_leaves_an_unpushed_walk_alone(walking_model, design):
    """core.step_adjustment in the loop (bench/motion/push_recovery.py, config ``stepping``): pushed back by 6 N s
    in the middle of the fifth step, the robot stays up and later landings move (the push leaves a sideways
    sway that the next steps take: about 14 mm inward on every other step); the same walk unpushed moves
    nothing, so it is the stabilized walk. (Backward at phase 0.5 stood at every decision lead tried, 0.10 to
    0.16 s, and fell without step adjustment; single pushes elsewhere flip with the lead: docs/motion.md.)"""
    pattern = plan_walk(walking_model, np.array([[0.0, 0.0], [1.2, 0.0]]))
    step = pattern.timeline.steps[4]
    for pushes in ((), (Push(step.t_start + 0.5 * (step.t_land - step.t_start), (-PUSH_IMPULSE, 0.0)),)):
        rec, stepper = hinf_outer_loop_walk(walking_model, design, pattern, pushes=pushes, stepping=True)
        print(
            f"pushes {len(pushes)}: {'FELL' if rec.fell else 'up'}, max tilt {np.degrees(rec.tilt.max()):.1f} deg, "
            f"moves {[(round(t, 2), i, np.round(1000 * m, 1).tolist()) for t, i, m in stepper.moves]}"
        )
        assert not rec.fell and np.degrees(rec.tilt.max()) < 15.0
        if not pushes:
            assert stepper.moves == [] and stepper.pattern is pattern
        else:
            # only steps after the push move; below 1 cm of predicted DCM error none does, so the largest is
            # well above that (a single move's size after the reach clipping is not a margin: three of 4.0-5.2 mm
            # on an AVX-512 CPU where the others had none, docs/decisions.md)
            assert stepper.moves and all(i >= 4 for _, i, _ in stepper.moves)
            assert max(np.linalg.norm(m) for _, _, m in stepper.moves) >= 0.005


def test_a_back_walk_steps_backward_to_its_goal_in_pybullet(walking_model, design):
    """Back steps (issue 10 item 3): 1.5 m straight behind and an L behind, walked facing +x (plan_walk facing=pi)
    under the integrated structure, at the forward gait's 0.11 m steps."""
    for path in ([[0.0, 0.0], [-1.5, 0.0]], [[0.0, 0.0], [-1.0, 0.0], [-1.0, -0.8]]):
        path = np.array(path)
        pattern = plan_walk(walking_model, path, facing=np.pi)
        rec = stabilized_hinf_walk(walking_model, design, pattern)
        error = float(np.linalg.norm(rec.base[-1, :2] - path[-1]))
        print(
            f"back walk to {path[-1].tolist()}: final error {100 * error:.1f} cm, max tilt "
            f"{np.degrees(rec.tilt.max()):.1f} deg, ZMP inside {rec.zmp_inside_fraction():.3f}"
        )
        assert abs(np.sin(pattern.pelvis_yaw[0])) < 1e-9 and np.cos(pattern.pelvis_yaw[0]) > 0  # facing +x
        assert pattern.footholds[2].position[0] < 0.0  # stepping toward -x
        assert not rec.fell and np.degrees(rec.tilt.max()) < 5.0
        assert error < 0.05 and rec.zmp_inside_fraction() >= 0.99


def test_side_steps_reach_a_goal_beside_the_robot_in_pybullet(walking_model, design):
    """Side steps (issue 10 item 3): 0.3 m to the left and to the right, facing +x (plan_walk facing -+pi/2): the
    leading foot steps side_step (3.5 cm) out, the other closes up beside it, about 0.05 m/s."""
    for goal, facing in (((0.0, 0.3), -np.pi / 2), ((0.0, -0.3), np.pi / 2)):
        path = np.array([[0.0, 0.0], goal])
        pattern = plan_walk(walking_model, path, facing=facing)
        rec = stabilized_hinf_walk(walking_model, design, pattern)
        error = float(np.linalg.norm(rec.base[-1, :2] - path[-1]))
        print(
            f"side walk to {goal}: {len(pattern.timeline.steps)} steps, final error {100 * error:.1f} cm, max tilt "
            f"{np.degrees(rec.tilt.max()):.1f} deg"
        )
        assert abs(np.sin(pattern.pelvis_yaw).max()) < 1e-6 and np.cos(pattern.pelvis_yaw[0]) > 0  # facing +x
        lead = pattern.footholds[2]
        assert lead.side == ("left" if goal[1] > 0 else "right") and abs(lead.position[0]) < 1e-9
        assert not rec.fell and np.degrees(rec.tilt.max()) < 5.0
        assert error < 0.03 and rec.zmp_inside_fraction() >= 0.99
