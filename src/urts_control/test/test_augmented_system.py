"""Augmented error system (16) and Assumption 4.1 (PBH observability), including provably unobservable choices."""

import numpy as np
import pytest

from urts_control.core.augmented_system import (
    A0,
    B0,
    UnobservableError,
    agent_error_system,
    default_sensor_fault_rows,
    unobservable_modes,
)
from urts_control.core.smoothing_model import fault_model


def _kalman_rank(A, C):
    """Rank of the observability matrix [C; CA; ...; CA^(N-1)]: an independent check of the PBH test.

    Used with h = 1, where the window model's entries are O(1) and the powers stay well scaled.
    """
    blocks, power = [], np.eye(A.shape[0])
    for _ in range(A.shape[0]):
        blocks.append(C @ power)
        power = A @ power
    return np.linalg.matrix_rank(np.vstack(blocks), tol=1e-8)


def test_blocks_of_eq_16():
    n, p1, p2, h = 2, 3, 2, 0.02
    aug = agent_error_system(n, p1=p1, p2=p2, h=h, sensor_fault_rows=(2, 5))  # bias on e[0] and de[1]
    A, B, C = np.kron(A0, np.eye(n)), np.kron(B0, np.eye(n)), np.kron(np.eye(3), np.eye(n))
    A1, C1 = fault_model(n, p1, h)
    A2, C2 = fault_model(2, p2, h)
    np.testing.assert_array_equal(aug.A[aug.plant, aug.plant], A)
    np.testing.assert_array_equal(aug.A[aug.plant, aug.f1], B @ C1)  # actuator fault enters through B
    np.testing.assert_array_equal(aug.A[aug.f1, aug.f1], A1)
    np.testing.assert_array_equal(aug.A[aug.f2, aug.f2], A2)
    assert not aug.A[aug.f1, aug.plant].any() and not aug.A[aug.f2, : aug.f2.start].any()
    np.testing.assert_array_equal(aug.B, np.vstack([B, np.zeros((aug.n_states - 3 * n, n))]))
    np.testing.assert_array_equal(aug.C[:, aug.plant], C)
    assert not aug.C[:, aug.f1].any()
    placement = np.zeros((3 * n, 2))
    placement[[2, 5], [0, 1]] = 1.0
    np.testing.assert_array_equal(aug.C[:, aug.f2], placement @ C2)  # C_bar = [C 0 C2]
    # v = [f1^(p1); f2^(p2)] enters only the fault windows
    assert aug.E.shape == (aug.n_states, n + 2) and not aug.E[aug.plant].any()
    assert aug.state_labels[aug.f2.start] == "f2[y2](t-0h)" and aug.measurement_labels[5] == "de[1]"


def test_only_eigenvalue_is_zero_so_pbh_at_zero_decides():
    aug = agent_error_system(2, sensor_fault_rows=(2, 3))
    scale = np.linalg.norm(aug.A)
    assert np.linalg.norm(np.linalg.matrix_power(aug.A, aug.n_states)) < 1e-9 * scale**aug.n_states


@pytest.mark.parametrize(
    "C0, rows",
    [
        (np.eye(3), None),  # default: faults on e and de rows
        (np.eye(3), ()),  # no sensor faults
        (np.array([[1.0, 0, 0], [0, 1, 0]]), (1,)),  # int e and a biased e, no rate sensor
    ],
)
def test_observable_configurations_pass_and_agree_with_the_kalman_rank(C0, rows):
    aug = agent_error_system(1, C0, h=1.0, sensor_fault_rows=rows)
    assert unobservable_modes(aug.A, aug.C).shape[1] == 0
    assert _kalman_rank(aug.A, aug.C) == aug.n_states


def test_default_rows_keep_faults_off_the_integral_measurement():
    assert default_sensor_fault_rows(np.eye(3), 2) == (2, 3, 4, 5)
    assert agent_error_system(2).sensor_fault_rows == (2, 3, 4, 5)


def test_bias_on_every_channel_of_y_int_e_e_de_is_unobservable_and_the_error_names_the_mode():
    with pytest.raises(UnobservableError) as caught:
        agent_error_system(1, np.eye(3), sensor_fault_rows=(0, 1, 2))
    message = str(caught.value)
    print(message)
    assert "eigenvalue 0" in message
    assert "int_e[0]" in message and "f2[y0]" in message  # the offset of int e vs the bias on its sensor
    assert "y0 = int_e[0]" in message  # the measurement row that causes it
    assert "drop the sensor fault channel" in message
    assert "loses PBH rank by 1" in message


def test_the_reported_mode_is_a_true_unobservable_direction():
    aug = agent_error_system(1, np.eye(3), h=1.0, sensor_fault_rows=(1, 2))
    # the unobservable variant built by hand (agent_error_system refuses it): a bias on all three rows
    A2, C2 = fault_model(3, aug.p2, aug.h)
    n_e = 3
    A = np.zeros((n_e + aug.p1 + A2.shape[0],) * 2)
    A[: aug.f2.start, : aug.f2.start] = aug.A[: aug.f2.start, : aug.f2.start]
    A[aug.f2.start :, aug.f2.start :] = A2
    C = np.hstack([aug.C[:, : aug.f2.start], C2])
    kernel = unobservable_modes(A, C)
    assert kernel.shape[1] == 1
    mode = kernel[:, 0]
    np.testing.assert_allclose(A @ mode, 0.0, atol=1e-12)
    np.testing.assert_allclose(C @ mode, 0.0, atol=1e-12)
    # the Kalman test agrees that the pair is unobservable (its unobservable subspace is the Jordan chain
    # through this eigenvector, so it is larger than the PBH kernel)
    assert _kalman_rank(A, C) < A.shape[0]
    # the mode: int e offset by c, seen by y0 = int e + f2[y0] with f2[y0] = -c (every window sample)
    assert abs(mode[0]) > 0 and np.allclose(mode[aug.f2.start :: 3], -mode[0])


def test_no_integral_measurement_is_unobservable_with_a_hint():
    with pytest.raises(UnobservableError, match="No measurement reads int e") as caught:
        agent_error_system(2, np.array([[0.0, 1, 0], [0, 0, 1]]), sensor_fault_rows=())
    assert "int_e[0]" in str(caught.value) and "int_e[1]" in str(caught.value)


def test_invalid_inputs_are_rejected():
    with pytest.raises(ValueError, match="3 columns"):
        agent_error_system(1, np.eye(2))
    with pytest.raises(ValueError, match="distinct rows"):
        agent_error_system(1, sensor_fault_rows=(1, 1))
    with pytest.raises(ValueError, match="distinct rows"):
        agent_error_system(1, sensor_fault_rows=(3,))
