"""The biped's servo design (the controller node's, y = [int e; e]) solved by a second SDP solver, SDPA
(sdpa-python, an interior-point method of its own) beside CLARABEL: the result passes the same verification
and performs like CLARABEL's (issue 10). docs/control.md, "Solver", has the figures.

The checks are recomputed here from K and L alone (closed loop, eigenvalues, the H-infinity norm by hinf.py),
on top of the verification inside the synthesis (which raises on failure), and compare rho and norms, not the
gain matrices: two solvers land on different points of the same optimal face.
"""

from dataclasses import replace

import numpy as np
import pytest

from urts_control.core.decomposition import synthesize_decomposed
from urts_control.core.deployment import SERVO_MEASUREMENTS, ControllerParams, design_spec
from urts_control.core.design import check_sampled_loop, design_gains
from urts_control.core.hinf import hinf_norm
from urts_control.core.lmi import MARGIN, closed_loop, noise_matrix
from urts_control.core.verification import HINF_RTOL

SECOND_SOLVER = "SDPA"
SOLVERS = ("CLARABEL", SECOND_SOLVER)


def servo_spec(solver: str, mode: str = "ftc"):
    spec, _ = design_spec("biped", ControllerParams.for_kind("biped", mode=mode), SERVO_MEASUREMENTS)
    return replace(spec, solver=solver)


def weights(spec):
    """(Q1, Q2, R, D) of the full system as design_gains builds them from the spec."""
    aug = spec.error_system()
    return (
        np.diag(spec.q1),
        spec.q2 * np.eye(aug.n_states),
        np.diag(spec.r),
        noise_matrix(aug.n_outputs, spec.measurement_noise),
    )


def independent_figures(spec, design):
    """(spectral abscissa, H-infinity norm) of the stabilised loop of K, L, computed here from the matrices."""
    A_t, G_t, C_z = closed_loop(design.aug, design.K, design.L, *weights(spec))
    norm = hinf_norm(A_t, G_t, C_z, rtol=HINF_RTOL / 10)
    return float(np.max(np.linalg.eigvals(A_t).real)), float(norm.value)


@pytest.fixture(scope="module")
def designs(tmp_path_factory):
    cache = tmp_path_factory.mktemp("gains")
    return {
        (solver, mode): design_gains(servo_spec(solver, mode), cache_dir=cache)
        for solver in SOLVERS
        for mode in ("ftc", "baseline")
    }


def test_the_second_solver_is_installed():
    import cvxpy as cp

    assert SECOND_SOLVER in cp.installed_solvers(), "sdpa-python (requirements.lock) is missing: run ./urts setup"


@pytest.mark.parametrize("mode", ["ftc", "baseline"])
def test_the_biped_servo_design_by_the_second_solver_verifies(designs, mode):
    """Solved by SDPA alone (no fallback), Hurwitz, and an H-infinity norm computed here <= rho."""
    spec, design = servo_spec(SECOND_SOLVER, mode), designs[(SECOND_SOLVER, mode)]
    assert design.solver == SECOND_SOLVER
    abscissa, norm = independent_figures(spec, design)
    print(
        f"{mode} by {design.solver}: rho {design.rho:.6g}, norm {norm:.6g}, spectral abscissa {abscissa:.4g}, "
        f"{design.synthesis_time_s:.2f} s"
    )
    assert abscissa < 0
    assert norm <= design.rho * (1 + HINF_RTOL)
    assert norm == pytest.approx(design.hinf_norm, rel=1e-3)
    assert check_sampled_loop(design, 0.01) < 1.0  # the 100 Hz loop the servo outer loop runs


def test_the_second_solvers_certificate_holds_with_the_margin():
    """The synthesis result itself: status verified, the unsplit Riccati-like inequality <= -margin at P."""
    spec = servo_spec(SECOND_SOLVER)
    aug, n = spec.error_system(), spec.n_dof
    q1 = np.asarray(spec.q1)
    result = synthesize_decomposed(
        aug,
        Q1_per_dof=[np.diag(q1[[i, n + i, 2 * n + i]]) for i in range(n)],
        Q2_per_dof=[spec.q2] * n,
        R_per_dof=[np.array([[r]]) for r in spec.r],
        solver=SECOND_SOLVER,
        measurement_noise=spec.measurement_noise,
    )
    print(
        f"SDPA: rho {result.rho:.6g}, norm {result.hinf_norm:.6g}, residual {result.lmi_residual:.4g}, "
        f"solve {result.solve_time_s:.3f} s"
    )
    assert result.solver == SECOND_SOLVER and result.status == "verified"
    assert result.lmi_residual <= -0.5 * MARGIN
    assert min(np.linalg.eigvalsh(result.P1).min(), np.linalg.eigvalsh(result.P2).min()) > 0


@pytest.mark.parametrize("mode", ["ftc", "baseline"])
def test_the_two_solvers_designs_perform_alike(designs, mode):
    """rho and the independently computed norms agree within 1 %; the loops' slowest poles within 1 %."""
    spec = servo_spec("CLARABEL", mode)
    figures = {
        solver: (designs[(solver, mode)].rho,) + independent_figures(spec, designs[(solver, mode)])
        for solver in SOLVERS
    }
    for solver, (rho, abscissa, norm) in figures.items():
        print(f"{mode} {solver}: rho {rho:.6g}, norm {norm:.6g}, spectral abscissa {abscissa:.4g}")
    (rho_a, abscissa_a, norm_a), (rho_b, abscissa_b, norm_b) = figures.values()
    assert rho_b == pytest.approx(rho_a, rel=0.01)
    assert norm_b == pytest.approx(norm_a, rel=0.01)
    assert abscissa_b == pytest.approx(abscissa_a, rel=0.01)
    # each certificate covers the other solver's design too: both norms are below both rhos (to 1 %)
    assert max(norm_a, norm_b) <= min(rho_a, rho_b) * 1.01
