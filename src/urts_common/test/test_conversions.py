"""Round trips through every shared conversion, and the rotation convention of eq. (3)."""

import numpy as np
import pytest

from urts_common import conversions as cv
from urts_common.frames import (
    euler_from_quaternion,
    nearest_branch,
    quaternion_from_euler,
    rotation_from_euler,
    rotation_from_quaternion,
    tilt_angle,
    wrap_angle,
)

RNG = np.random.default_rng(3)


def test_euler_quaternion_rotation_agree():
    for _ in range(50):
        phi, theta, psi = RNG.uniform(-1.4, 1.4, 3)
        R = rotation_from_euler(phi, theta, psi)
        Rz = np.array([[np.cos(psi), -np.sin(psi), 0], [np.sin(psi), np.cos(psi), 0], [0, 0, 1]])
        Ry = np.array([[np.cos(theta), 0, np.sin(theta)], [0, 1, 0], [-np.sin(theta), 0, np.cos(theta)]])
        Rx = np.array([[1, 0, 0], [0, np.cos(phi), -np.sin(phi)], [0, np.sin(phi), np.cos(phi)]])
        np.testing.assert_allclose(R, Rz @ Ry @ Rx, atol=1e-12)
        q = quaternion_from_euler(phi, theta, psi)
        np.testing.assert_allclose(rotation_from_quaternion(q), R, atol=1e-12)
        np.testing.assert_allclose(euler_from_quaternion(q), [phi, theta, psi], atol=1e-9)
    assert tilt_angle(quaternion_from_euler(0.3, 0.0, 2.0)) == pytest.approx(0.3)
    assert wrap_angle(2.5 * np.pi) == pytest.approx(0.5 * np.pi)
    assert wrap_angle(-2.5 * np.pi) == pytest.approx(-0.5 * np.pi)
    assert nearest_branch(0.1, 2.0 * np.pi) == pytest.approx(2.0 * np.pi + 0.1)  # a turn round later
    assert nearest_branch(3.1, -3.1) == pytest.approx(3.1 - 2.0 * np.pi)


def test_time_round_trip():
    for t in (0.0, 0.001, 12.345678912, 1e5 + 0.5):
        assert cv.seconds(cv.to_time(t)) == pytest.approx(t, abs=1e-9)


def test_odometry_round_trip_keeps_world_velocities_and_puts_body_twist_in_msg():
    q = quaternion_from_euler(0.1, -0.2, 1.0)
    v, w = np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.2, 0.3])
    msg = cv.make_odometry(4.5, [1, 2, 3], q, v, w, child_frame_id="team_1/uav/base_link")
    body_v = cv.vector3_to_array(msg.twist.twist.linear)
    np.testing.assert_allclose(body_v, rotation_from_quaternion(q).T @ v, atol=1e-12)
    t, p, q2, v2, w2 = cv.odometry_to_arrays(msg)
    assert t == pytest.approx(4.5)
    np.testing.assert_allclose(p, [1, 2, 3])
    np.testing.assert_allclose(q2, q)
    np.testing.assert_allclose(v2, v, atol=1e-12)
    np.testing.assert_allclose(w2, w, atol=1e-12)
    assert cv.odometry_yaw(msg) == pytest.approx(1.0)


def test_path_round_trip_and_heading():
    pts = np.array([[0, 0], [1, 0], [1, 1]], dtype=float)
    msg = cv.make_path(1.0, pts)
    np.testing.assert_allclose(cv.path_to_array(msg)[:, :2], pts)
    yaws = [euler_from_quaternion(cv.quaternion_to_array(p.pose.orientation))[2] for p in msg.poses]
    np.testing.assert_allclose(yaws, [0, np.pi / 2, np.pi / 2], atol=1e-12)
    assert cv.path_to_array(cv.make_path(1.0, [])).shape == (0, 3)  # an action behaviour's empty segment
    assert len(cv.make_path(1.0, [[2.0, 3.0, 4.0]]).poses) == 1


def test_joint_state_reorders_by_name_and_names_missing_joint():
    msg = cv.make_joint_state(2.0, ["b", "a"], position=[2, 1], velocity=[20, 10])
    t, q, qd, eff = cv.joint_state_to_arrays(msg, ["a", "b"])
    np.testing.assert_allclose(q, [1, 2])
    np.testing.assert_allclose(qd, [10, 20])
    np.testing.assert_allclose(eff, [0, 0])
    with pytest.raises(cv.InvalidMessage, match="'c'"):
        cv.joint_state_to_arrays(msg, ["a", "c"])


def test_joint_trajectory_round_trip():
    times = 10.0 + np.arange(5) * 0.01
    q = RNG.normal(size=(5, 3))
    msg = cv.make_joint_trajectory(10.0, ["a", "b", "c"], times, q, 2 * q, 3 * q)
    t2, q2, qd2, qdd2 = cv.joint_trajectory_to_arrays(msg)
    np.testing.assert_allclose(t2, times, atol=1e-9)
    np.testing.assert_allclose(q2, q)
    np.testing.assert_allclose(qd2, 2 * q)
    np.testing.assert_allclose(qdd2, 3 * q)


def test_a_sample_in_any_window_reads_back_as_the_same_time_to_the_bit():
    """Windows stamped at their first sample, as the motion planner sends them: a sample sits at a different
    offset in each, and must still read back as one float (and as the time a measurement of that instant reads
    as), or a controller that samples one window or the next, as wall timing has it, steps from two reference
    values (tests/test_biped_determinism; offsets computed in floats were 1 ns off in most windows)."""
    grid = 0.01 * np.arange(120)  # the pattern's sample times: not exact decimals (0.01 * 41 = 0.41000000000000003)
    q = RNG.normal(size=(120, 2))
    for k in range(40, 90):
        read = set()
        for first in range(k - 30, k + 1):
            window = slice(first, first + 31)
            times = cv.joint_trajectory_to_arrays(
                cv.make_joint_trajectory(float(grid[first]), ["a", "b"], grid[window], q[window])
            )[0]
            read.add(float(times[k - first]))
        measured = cv.joint_state_to_arrays(cv.make_joint_state(float(grid[k]), ["a"], position=[0.0]), ["a"])[0]
        assert read == {measured}, (k, sorted(read))


def test_uav_trajectory_round_trip():
    k = 4
    times = 3.0 + 0.1 * np.arange(k)
    pos, vel, acc = (RNG.normal(size=(k, 3)) for _ in range(3))
    yaw, yr, ya = (RNG.uniform(-3, 3, k) for _ in range(3))
    out = cv.uav_trajectory_to_arrays(cv.make_uav_trajectory(3.0, times, pos, yaw, vel, yr, acc, ya))
    for got, want in zip(out, (times, pos, yaw, vel, yr, acc, ya)):
        np.testing.assert_allclose(got, want, atol=1e-9)


def test_command_round_trip_and_missing_channel():
    msg = cv.make_command(1.0, ["thrust", "torque_x"], [10.0, 0.5])
    np.testing.assert_allclose(cv.command_to_array(msg, ["torque_x", "thrust"]), [0.5, 10.0])
    with pytest.raises(cv.InvalidMessage, match="torque_z"):
        cv.command_to_array(msg, ["torque_z"])


def test_occupancy_grid_round_trip():
    grid = np.zeros((4, 6), dtype=np.int8)
    grid[1, 2] = 100
    grid[3, 5] = -1
    g2, res, origin = cv.occupancy_grid_to_array(cv.make_occupancy_grid(0.0, grid, 0.5, (1.0, 2.0)))
    np.testing.assert_array_equal(g2, grid)
    assert res == 0.5 and origin == (1.0, 2.0)
