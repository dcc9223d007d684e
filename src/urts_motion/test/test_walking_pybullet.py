"""Closed-loop walking in pybullet (1 kHz physics) under the harness's joint PD.

The PD is a stand-in until the H-infinity controller of urts_control lands:
see walking_sim.py. Thresholds: base (pelvis) height stays above 0.25 m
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


@pytest.mark.parametrize("name", sorted(PATHS))
def test_biped_walks_the_path_in_pybullet(walking_model, name):
    path = np.array(PATHS[name])
    pattern = plan_walk(walking_model, path)
    assert pattern.ik.ok, pattern.ik.problems()
    rec = simulate_walk(pattern, physics_hz=1000.0, implicit=True)
    steps = pattern.timeline.steps
    speed = pattern.path.length / (steps[-1].t_land - steps[0].t_start)
    error = float(np.linalg.norm(rec.base[-1, :2] - path[-1]))
    inside = rec.zmp_inside_fraction()
    print(f"{name}: speed {speed:.3f} m/s, final error {error * 100:.1f} cm, min base z {rec.base[:, 2].min():.3f} m, "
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
