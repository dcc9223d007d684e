"""The FTC as the outer loop of position servos (core.servo_outer_loop), without ROS."""

import numpy as np
import pytest

from urts_control.core.design import DesignSpec, design_gains
from urts_control.core.servo_outer_loop import ServoedJointModel, ServoOuterLoop

SERVO_ROWS = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))  # y = [int e; e]


@pytest.fixture(scope="module")
def design(tmp_path_factory):
    spec = DesignSpec(
        n_dof=2, C0=SERVO_ROWS, q1=(10.0, 10.0, 100.0, 100.0, 1.0, 1.0), r=(0.1, 0.1), method="decomposed"
    )
    return design_gains(spec, cache_dir=tmp_path_factory.mktemp("gains"))


def test_servoed_joint_model_is_a_unit_double_integrator():
    model = ServoedJointModel(3)
    np.testing.assert_array_equal(model.mass_matrix(np.ones(3)), np.eye(3))
    np.testing.assert_array_equal(model.bias_forces(np.ones(3), np.ones(3)), np.zeros(3))


def test_a_sagging_servo_is_corrected_and_the_sag_shows_as_an_actuator_fault(design):
    """Servo: the joint reaches its target minus a sag that appears at 1 s (a load), over a 20 ms lag; the
    weights are the controller node's biped defaults."""
    period, lag = 0.01, 0.02
    loop = ServoOuterLoop(design, period)
    q = np.zeros(2)
    qd = np.zeros(2)
    errors, faults = [], []
    for k in range(1000):
        t = k * period
        r = np.array([0.2 * np.sin(t), 0.0])
        rd, rdd = np.array([0.2 * np.cos(t), 0.0]), np.array([-0.2 * np.sin(t), 0.0])
        out = loop.step(q, qd, r, rd, rdd)
        c, _ = loop.correction_at(period)
        target = np.array([0.2 * np.sin(t + period), 0.0]) + c
        sag = np.array([0.0, -0.03]) if t >= 1.0 else np.zeros(2)
        q_next = q + (target + sag - q) * (1 - np.exp(-period / lag))
        qd, q = (q_next - q) / period, q_next
        errors.append(q - r)
        faults.append(out.actuator_fault)
    errors = np.array(errors)
    late = np.max(np.abs(errors[900:]), axis=0)
    print(
        f"max |e| of the sagging joint 1-2 s {np.max(np.abs(errors[100:200, 1])):.4f}, 9-10 s {late[1]:.6f} rad; "
        f"tracking joint 9-10 s {late[0]:.4f} rad"
    )
    assert late[1] < 2e-4  # 9-10 s: the sag is taken up (the node's slow weights)
    assert late[0] < 3e-3  # the sine is tracked through the servo's lag
    assert np.max(np.abs(errors[100:110, 1])) > 0.005  # it did show when it appeared
    assert np.abs(loop.correction[1] - 0.03) < 3e-3  # by raising the target by the sag
    assert np.all(np.isfinite(faults))
    # the estimate of that offset on the servo target is -c, in rad; f1 (rad/s^2) has gone back to about zero
    assert np.abs(loop.target_offset_estimate()[1] - (-0.03)) < 3e-3
    assert np.abs(faults[-1][1]) < 0.05 * np.max(np.abs(np.array(faults)[:, 1]))
