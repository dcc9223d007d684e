"""Closed-loop walking in pybullet (1 kHz physics) under the joints' position servos, alone and with
urts_control's H-infinity FTC as their outer loop (core.servo_outer_loop, every 10 ms).

Thresholds: base (pelvis) height stays above 0.25 m
(nominal 0.292 m), tilt under 20 deg, measured ZMP inside the support polygon
for >= 99 % of single-support samples, final error < 0.2 m, and walking
speed >= 0.1 m/s.
"""
import numpy as np
import pytest

from urts_motion.core.walking import plan_walk
from walking_sim import simulate_walk

MIN_BASE_HEIGHT = 0.25
PATHS = {
    "straight_3m": [[0.0, 0.0], [3.0, 0.0]],
    "L_90deg": [[0.0, 0.0], [1.5, 0.0], [1.5, 1.5]],
}


@pytest.fixture(scope="module")
def servo_ftc_design(tmp_path_factory):
    """The controller node's biped design for servo actuation: default weights, y = [int e; e]."""
    from urts_control.core.controller import design_gains
    from urts_control.node import SERVO_MEASUREMENTS, default_parameters, design_spec

    spec, _ = design_spec("biped", default_parameters("biped"), SERVO_MEASUREMENTS)
    return design_gains(spec, cache_dir=tmp_path_factory.mktemp("gains"))


@pytest.mark.parametrize("controller", ["servo", "hinf_outer_loop"])
@pytest.mark.parametrize("name", sorted(PATHS))
def test_biped_walks_the_path_in_pybullet(walking_model, servo_ftc_design, name, controller):
    from urts_control.core.servo_outer_loop import ServoOuterLoop

    path = np.array(PATHS[name])
    pattern = plan_walk(walking_model, path)
    assert pattern.ik.ok, pattern.ik.problems()
    loop = ServoOuterLoop(servo_ftc_design, 0.01) if controller == "hinf_outer_loop" else None
    rec = simulate_walk(pattern, physics_hz=1000.0, implicit=True, outer_loop=loop, control_period=0.01)
    steps = pattern.timeline.steps
    speed = pattern.path.length / (steps[-1].t_land - steps[0].t_start)
    error = float(np.linalg.norm(rec.base[-1, :2] - path[-1]))
    inside = rec.zmp_inside_fraction()
    print(f"{name} ({controller}): speed {speed:.3f} m/s, final error {error * 100:.1f} cm, min base z {rec.base[:, 2].min():.3f} m, "
          f"max tilt {np.degrees(rec.tilt.max()):.2f} deg, ZMP inside {100 * inside:.2f} % of {rec.single_support.sum()} SS samples")
    assert not rec.fell
    assert rec.base[:, 2].min() > MIN_BASE_HEIGHT
    assert np.degrees(rec.tilt.max()) < 20.0
    assert rec.single_support.sum() > 0.5 * len(steps) * walking_model.params.gait.single_support * 1000
    assert inside >= 0.99
    assert error < 0.2
    assert speed >= 0.1


def test_biped_turns_in_place_then_walks_when_the_path_starts_sideways(walking_model):
    """The behaviour layer hands over segments that start at any heading (a TURNING segment has no path)."""
    from urts_motion.core.walking import standing_feet

    path = np.array([[0.0, 0.0], [0.0, 1.2]])  # the robot faces +x, the path goes +y
    feet = standing_feet(path[0], 0.0, walking_model.params.footsteps.foot_spacing)
    pattern = plan_walk(walking_model, path, start_feet=feet)
    assert pattern.ik.ok, pattern.ik.problems()
    rec = simulate_walk(pattern, physics_hz=1000.0, implicit=True)
    error = float(np.linalg.norm(rec.base[-1, :2] - path[-1]))
    print(f"sideways start: final error {error * 100:.1f} cm, min base z {rec.base[:, 2].min():.3f} m, "
          f"max tilt {np.degrees(rec.tilt.max()):.2f} deg, ZMP inside {100 * rec.zmp_inside_fraction():.2f} %")
    assert not rec.fell
    assert rec.base[:, 2].min() > MIN_BASE_HEIGHT and np.degrees(rec.tilt.max()) < 20.0
    assert rec.zmp_inside_fraction() >= 0.99
    assert error < 0.2
    assert abs(pattern.footholds[-1].yaw - np.pi / 2) < 0.05  # it ends facing along the path



@pytest.mark.parametrize("change", ["same_path", "stop"])
def test_a_walk_spliced_mid_step_keeps_walking_in_pybullet(walking_model, change):
    """replan_walk along the very same path, or stop_walk, at 5.21 s (mid-step) of the 3 m walk. The same-path
    replan used to fall within 2 s: the dynamics filter put the final pass's kept samples in front of an
    earlier pass's links, and the finite differences spiked at the splice."""
    from urts_motion.core.walking import replan_walk, stop_walk

    path = np.array(PATHS["straight_3m"])
    walk = plan_walk(walking_model, path)
    if change == "same_path":
        spliced = replan_walk(walking_model, walk, path, 5.21)
    else:
        spliced = stop_walk(walking_model, walk, 5.21)
        assert spliced.t[-1] < 8.0 < walk.t[-1]  # standing within a few steps
    assert spliced.ik.ok, spliced.ik.problems()
    rec = simulate_walk(spliced, physics_hz=1000.0, implicit=True)
    print(f"{change}: min base z {rec.base[:, 2].min():.3f} m, max tilt {np.degrees(rec.tilt.max()):.2f} deg, "
          f"ZMP inside {100 * rec.zmp_inside_fraction():.2f} %, final x {rec.base[-1, 0]:.3f} m")
    assert not rec.fell
    assert rec.base[:, 2].min() > MIN_BASE_HEIGHT and np.degrees(rec.tilt.max()) < 5.0
    assert rec.zmp_inside_fraction() >= 0.99
    if change == "same_path":
        assert np.linalg.norm(rec.base[-1, :2] - path[-1]) < 0.2
