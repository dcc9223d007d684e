"""Decomposition into n per-DOF problems (eq. (29), Remark 5): Kronecker reassembly and the assembled guarantee."""

import numpy as np
import pytest

from urts_control.core.augmented_system import agent_error_system
from urts_control.core.decomposition import dof_blocks, synthesize_decomposed
from urts_control.core.hinf import hinf_norm_hamiltonian
from urts_control.core.lmi import closed_loop, noise_matrix
from urts_control.core.synthesis import synthesize

N_DOF = 2
Q1_PER_DOF = [np.diag([1.0, 10.0, 1.0]), np.diag([5.0, 50.0, 2.0])]  # Remark 5: each DOF its own weights
R_PER_DOF = [np.array([[0.1]]), np.array([[0.2]])]


@pytest.fixture(scope="module")
def alike():
    # C = C0 (x) I_n and alike faults: an actuator fault on every input and a bias on every e row
    aug = agent_error_system(N_DOF, np.eye(3), sensor_fault_rows=(2, 3))
    return aug, synthesize_decomposed(aug, Q1_per_dof=Q1_PER_DOF, R_per_dof=R_PER_DOF)


def test_per_dof_blocks_are_the_subsystems_29(alike):
    aug, _ = alike
    blocks = dof_blocks(aug)
    assert len(blocks) == N_DOF
    for i, block in enumerate(blocks):
        sub = block.subsystem
        assert sub.n_dof == 1 and sub.sensor_fault_rows == (1,)
        np.testing.assert_array_equal(aug.A[np.ix_(block.states, block.states)], sub.A)
        np.testing.assert_array_equal(aug.C[np.ix_(block.outputs, block.states)], sub.C)
        # alike channels: DOF i owns every state c*n + i (component-major layout of eq. (16))
        np.testing.assert_array_equal(block.states, np.arange(sub.n_states) * N_DOF + i)


def test_gains_reassemble_with_the_kronecker_structure_of_remark_5(alike):
    aug, result = alike
    sub = dof_blocks(aug)[0].subsystem
    per_dof = [synthesize(sub, Q1=Q1_PER_DOF[i], R=R_PER_DOF[i]) for i in range(N_DOF)]
    unit = np.eye(N_DOF)
    # K = [v_1 ... v_n]^T with v_i = K_i (x) e_i; L = sum_i L_i (x) e_i e_i^T
    K = np.vstack([np.kron(per_dof[i].K, unit[i]) for i in range(N_DOF)])
    L = sum(np.kron(per_dof[i].L, np.outer(unit[i], unit[i])) for i in range(N_DOF))
    np.testing.assert_allclose(result.K, K, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(result.L, L, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(result.rho_per_dof, [r.rho for r in per_dof], rtol=1e-6)
    assert result.rho == pytest.approx(max(r.rho for r in per_dof))


def test_assembled_closed_loop_meets_the_guarantee(alike):
    aug, result = alike
    assert result.status == "verified" and result.lmi_residual < 0
    A_t, G_t, C_z = closed_loop(
        aug, result.K, result.L, result.Q1, result.Q2, result.R, noise_matrix(aug.n_outputs, result.measurement_noise)
    )
    assert np.max(np.linalg.eigvals(A_t).real) < 0
    norm = hinf_norm_hamiltonian(A_t, G_t, C_z, rtol=1e-7)
    print(f"assembled: rho {result.rho:.6g}, per DOF {result.rho_per_dof}, independent norm {norm:.6g}")
    assert norm <= result.rho * (1 + 1e-4)
    np.testing.assert_allclose(norm, result.hinf_norm, rtol=1e-5)


def test_decomposed_rho_is_no_worse_than_the_full_synthesis(alike):
    aug, result = alike
    full = synthesize(aug, Q1=result.Q1, Q2=result.Q2, R=result.R)
    print(
        f"full rho {full.rho:.6g} ({full.solve_time_s:.2f} s), decomposed {result.rho:.6g} "
        f"({result.solve_time_s:.2f} s)"
    )
    assert result.rho <= full.rho * (1 + 1e-3)


def test_identical_dofs_share_one_solve_with_the_same_gains():
    aug = agent_error_system(3, np.eye(3), sensor_fault_rows=())
    shared = synthesize_decomposed(aug)
    separate = synthesize_decomposed(aug, reuse_identical=False)
    assert shared.details["subproblems_solved"] == 1 and separate.details["subproblems_solved"] == 3
    np.testing.assert_allclose(shared.K, separate.K, rtol=1e-9)
    # identical K_i: K = K_0 (x) I_n
    single = synthesize(dof_blocks(aug)[0].subsystem)
    np.testing.assert_allclose(shared.K, np.kron(single.K, np.eye(3)), rtol=1e-6, atol=1e-9)


def test_faults_on_some_dofs_only_still_split_and_verify():
    aug = agent_error_system(2, np.eye(3), sensor_fault_rows=(2,))  # bias on e[0] only
    result = synthesize_decomposed(aug)
    assert [b.subsystem.n_states for b in dof_blocks(aug)] == [9, 6]
    assert result.status == "verified" and result.hinf_norm <= result.rho * (1 + 1e-4)


def test_a_coupled_system_is_refused():
    from dataclasses import replace

    aug = agent_error_system(2, np.eye(3), sensor_fault_rows=())
    A = aug.A.copy()
    A[2, 1] = 0.5  # e[0]' driven by int e[1]: the DOFs no longer separate
    with pytest.raises(ValueError, match="eq. \\(29\\) does not apply|coupled"):
        dof_blocks(replace(aug, A=A))
