import numpy as np
import pytest

from urts_motion.core.flight import FlightParams, lawnmower, plan_flight


@pytest.fixture(scope="module")
def lawn():
    waypoints = lawnmower(width=10.0, height=7.0, lanes=8, altitude=3.0)
    assert len(waypoints) == 16
    params = FlightParams()
    return waypoints, params, plan_flight(waypoints, params)


def test_lawnmower_reference_respects_limits(lawn):
    waypoints, params, ref = lawn
    acc = np.linalg.norm(ref.acceleration, axis=1)
    speed = np.linalg.norm(ref.velocity, axis=1)
    assert acc.max() <= params.max_acceleration
    assert speed.max() <= params.max_speed + 1e-9
    assert np.allclose(ref.position[0], waypoints[0]) and np.allclose(ref.position[-1], waypoints[-1], atol=1e-6)
    assert speed[0] < 1e-9 and speed[-1] < 1e-3  # hover to hover


def test_no_spikes_at_corners(lawn):
    _, params, ref = lawn
    jerk = np.linalg.norm(np.diff(ref.acceleration, axis=0), axis=1) / params.dt
    # A corner taken without slowing would need jerk of order v^2/(r dt);
    # the smoothed profile bounds it by a_max over the smoothing window.
    assert jerk.max() < 4.0 * params.max_acceleration / params.smoothing_time
    assert np.abs(ref.yaw_rate).max() < 1.5 * params.max_yaw_rate


def test_flight_derivatives_are_consistent(lawn):
    _, params, ref = lawn
    dt = params.dt
    fd_v = (ref.position[2:] - ref.position[:-2]) / (2 * dt)
    fd_a = (ref.velocity[2:] - ref.velocity[:-2]) / (2 * dt)
    fd_yaw = (ref.yaw[2:] - ref.yaw[:-2]) / (2 * dt)
    assert np.abs(fd_v - ref.velocity[1 : -2 + 1]).max() < 1e-3
    assert np.abs(fd_a - ref.acceleration[1:-1]).max() < 0.03 * params.max_acceleration
    assert np.abs(fd_yaw - ref.yaw_rate[1:-1]).max() < 0.01
    assert ref.r.shape == (len(ref.t), 4)


def test_fixed_yaw_mode():
    ref = plan_flight([[0, 0, 1], [3, 4, 1]], FlightParams(yaw_mode="fixed", fixed_yaw=0.3))
    assert np.all(ref.yaw == 0.3) and not ref.yaw_rate.any()
    heading = plan_flight([[0, 0, 1], [3, 4, 1]])
    assert np.allclose(heading.yaw, np.arctan2(4, 3), atol=1e-6)


def test_turn_in_place_is_smooth_and_bounded():
    from urts_motion.core.flight import turn_in_place

    params = FlightParams(max_yaw_rate=1.0)
    ref = turn_in_place([1.0, 2.0, 3.0], 0.5, 2.0 * np.pi, params)
    assert np.allclose(ref.position, [1.0, 2.0, 3.0]) and not ref.velocity.any()
    assert ref.yaw[0] == 0.5 and ref.yaw[-1] == pytest.approx(0.5 + 2.0 * np.pi, abs=1e-6)
    assert np.abs(ref.yaw_rate).max() == pytest.approx(1.0, rel=1e-3)
    assert max(abs(ref.yaw_rate[0]), abs(ref.yaw_rate[-1]), abs(ref.yaw_acceleration[0])) < 1e-6  # rest to rest
    dt = params.dt  # rate and acceleration are the derivatives of the yaw (central differences)
    assert np.allclose(np.gradient(ref.yaw, dt)[1:-1], ref.yaw_rate[1:-1], atol=1e-3)
    assert np.allclose(np.gradient(ref.yaw_rate, dt)[1:-1], ref.yaw_acceleration[1:-1], atol=1e-3)
