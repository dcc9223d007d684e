"""The 16-waypoint lawnmower flown in pybullet with urts_control's H-infinity controller (no ROS).

flight_sim.py closes the loop: urts_sim_bridge's quadrotor, the controller
node's UAV design and its reference sampling. The whole 80 s path plus 2 s of
hover is flown (about 2-4 s wall, plus the gain synthesis the first time the
gain cache lacks it). Thresholds leave about 5x margin over what is observed
(docs/BENCHMARKS.md, bench/motion/fly_lawnmower.py).
"""

import numpy as np
import pytest
from flight_sim import fly, node_design

from urts_motion.core.flight import FlightParams, lawnmower, plan_flight


@pytest.fixture(scope="module")
def flight():
    waypoints = lawnmower(width=10.0, height=7.0, lanes=8, altitude=3.0)
    assert len(waypoints) == 16
    params = FlightParams()
    reference = plan_flight(waypoints, params)
    return waypoints, reference, fly(reference, node_design())


def test_uav_flies_the_lawnmower_in_pybullet(flight):
    waypoints, reference, rec = flight
    error = rec.position_error
    print(
        f"lawnmower in pybullet: {rec.t[-1]:.1f} s, position error RMS {rec.rms(error) * 100:.2f} cm, "
        f"max {error.max() * 100:.2f} cm, final {error[-1] * 100:.2f} cm, yaw error max "
        f"{np.degrees(rec.yaw_error.max()):.2f} deg, saturated {100 * rec.saturated.mean():.1f} % of periods"
    )
    assert not rec.diverged
    assert rec.t[-1] >= reference.t[-1]  # the whole path was flown
    assert rec.rms(error) < 0.05
    assert error.max() < 0.15
    assert error[-1] < 0.05 and np.linalg.norm(rec.pose[-1, :3] - waypoints[-1]) < 0.05  # hovering at the end
    assert rec.yaw_error.max() < np.radians(3.0)
    assert np.degrees(np.abs(rec.pose[:, 3:5]).max()) < 20.0
    assert rec.saturated.mean() < 0.01


def test_flown_path_turns_every_corner(flight):
    """Each lane end is reached: the flown path comes as close to every waypoint as the reference does (the
    smoothing spline rounds the corners), within the tracking error."""
    waypoints, reference, rec = flight
    for w in waypoints:
        planned = np.linalg.norm(reference.position - w, axis=1).min()
        flown = np.linalg.norm(rec.pose[:, :3] - w, axis=1).min()
        assert flown < planned + 0.05, (w, planned, flown)
