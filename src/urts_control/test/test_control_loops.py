"""The deployed controller's per-period policies (core.control_loops), without ROS: holds, ground, safe answers."""

import numpy as np
import pytest

from urts_common.robots import QuadrotorParams
from urts_control.core.agents import UavModel
from urts_control.core.augmented_system import agent_error_system
from urts_control.core.control_loops import LANDED_HEIGHT, ServoLoop, UavLoop
from urts_control.core.controller import UavTrackingController
from urts_control.core.servo_outer_loop import ServoOuterLoop

PERIOD = 0.01


@pytest.fixture
def uav_loop(lqr_gains):
    aug = agent_error_system(6, actuator_faults=True)
    design = lqr_gains(aug, q1=[10, 10, 10, 300, 300, 300] * 2 + [1, 1, 1, 3, 3, 3], r=[0.1] * 6)
    return UavLoop(UavTrackingController(UavModel(QuadrotorParams()), design, PERIOD), "ftc")


def _reference(loop, times, position, yaw=None):
    n = len(times)
    position = np.broadcast_to(np.asarray(position, float), (n, 3))
    yaw = np.zeros(n) if yaw is None else np.asarray(yaw, float)
    zeros = np.zeros((n, 3))
    loop.set_reference(np.asarray(times, float), position, yaw, zeros, np.zeros(n), zeros, np.zeros(n))


def test_a_landed_uav_keeps_its_motors_off_until_its_reference_leaves_the_ground(uav_loop):
    on_ground = np.array([1.0, 2.0, LANDED_HEIGHT - 0.04, 0.0, 0.0, 0.3])
    answer = uav_loop.step(0.0, on_ground, np.zeros(6))
    assert answer.mode == "hold" and not answer.command.any() and answer.step is None and answer.residual == 0.0
    _reference(uav_loop, [0.0, 1.0], [1.0, 2.0, LANDED_HEIGHT - 0.04])  # a reference that rests on the ground
    assert not uav_loop.step(0.01, on_ground, np.zeros(6)).command.any()
    _reference(uav_loop, [0.0, 1.0], [1.0, 2.0, 2.0])
    lifting = uav_loop.step(0.02, on_ground, np.zeros(6))
    assert lifting.mode == "ftc" and lifting.step is not None
    assert lifting.command[0] > QuadrotorParams().mass * QuadrotorParams().gravity  # thrust above its weight


def test_an_airborne_uav_without_a_reference_hovers_where_it_was_first_measured(uav_loop):
    first = np.array([3.0, -1.0, 5.0, 0.0, 0.0, 0.5])
    answer = uav_loop.step(0.0, first, np.zeros(6))
    assert answer.mode == "hold" and answer.step is not None
    uav_loop.step(0.01, first + [0.5, 0, 0, 0, 0, 0], np.zeros(6))  # pushed: the hold stays the first pose
    np.testing.assert_allclose(uav_loop.hold[1], [3.0, -1.0, 5.0, 0.5])


def test_a_non_finite_uav_measurement_is_answered_with_zero_command_and_a_reset(uav_loop):
    pose = np.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0])
    uav_loop.step(0.0, pose, np.zeros(6))
    answer = uav_loop.step(0.01, pose * np.nan, np.zeros(6))
    assert answer.warning and np.array_equal(answer.command, np.zeros(4))
    assert uav_loop.controller.pid.estimate is None  # reset: the next finite measurement starts afresh
    assert np.isfinite(uav_loop.step(0.02, pose, np.zeros(6)).command).all()


def test_a_uav_reference_goes_on_the_branch_of_the_measured_yaw(uav_loop):
    for k, yaw in enumerate([3.0, -3.0, -2.0]):  # wound past +pi: 2 pi - 2 unwrapped
        uav_loop.step(k * PERIOD, np.array([0, 0, 5.0, 0, 0, yaw]), np.zeros(6))
    assert uav_loop.measured_yaw == pytest.approx(2 * np.pi - 2.0)
    _reference(uav_loop, [0.0, 1.0], [0, 0, 5.0], yaw=[0.2, 0.2])  # wrapped, as a quaternion carries it
    assert uav_loop.reference[1][0, 3] == pytest.approx(2 * np.pi + 0.2)


def _servo_loop(lqr_gains=None):
    outer = None
    if lqr_gains is not None:
        aug = agent_error_system(12, np.array([[1.0, 0, 0], [0, 1.0, 0]]), actuator_faults=True)
        outer = ServoOuterLoop(lqr_gains(aug), PERIOD)
    return ServoLoop(PERIOD, "ftc", outer_loop=outer)


@pytest.mark.parametrize("ftc", [False, True])
def test_a_servo_biped_holds_its_first_posture_then_answers_the_reference_one_period_ahead(lqr_gains, ftc):
    loop = _servo_loop(lqr_gains if ftc else None)
    q0 = np.linspace(-0.2, 0.2, 12)
    held = loop.step(0.0, q0, np.zeros(12))
    np.testing.assert_allclose(held.command, q0, atol=1e-9)
    times = np.array([0.0, 0.01, 0.02])
    ramp = np.outer(times, np.ones(12))  # q_r = t on every joint
    loop.reference = (times, ramp, np.ones((3, 12)), np.zeros((3, 12)))
    assert loop.reaches(0.01) and not loop.reaches(0.015)
    answer = loop.step(0.0, np.zeros(12), np.ones(12))
    correction = answer.command - 0.01  # q_r(t_k + T) plus the outer loop's correction, if any
    assert np.abs(correction).max() < (0.05 if ftc else 1e-12)
    assert (answer.step is not None) == ftc and answer.mode == ("ftc" if ftc else "servo")


def test_a_servo_biped_holds_its_last_targets_on_a_non_finite_measurement_and_has_no_answer_before_a_posture():
    loop = _servo_loop()
    assert loop.step(0.0, np.full(12, np.nan), np.zeros(12)).command is None
    q0 = np.full(12, 0.1)
    loop.step(0.01, q0, np.zeros(12))
    times = np.array([0.0, 1.0])
    loop.reference = (times, np.full((2, 12), np.nan), np.zeros((2, 12)), np.zeros((2, 12)))
    answer = loop.step(0.02, q0, np.zeros(12))
    assert answer.warning and np.array_equal(answer.command, q0)
