"""H-infinity observer-based PID fault-tolerant synthesis: a corrected Theorem 1 (paper eqs. (17)-(20)).

The full derivation is in docs/control.md; the essentials:

* Observer x_hat' = A_bar x_hat + B_bar u + L (y - C_bar x_hat) (eq. (17) with the
  standard sign), control u = K x_hat (eq. (18)), estimation error
  e_hat = x_bar - x_hat with e_hat' = (A_bar - L C_bar) e_hat + E v. The
  disturbance enters the plant block and the estimation-error block alike
  (the paper's v_tilde = [v_bar; 0] omits the latter).
* The fault-model modes of A_bar sit at 0 and no K moves them. They are
  treated as exogenous signals: K = [K_e, K_F1, K_F2] with K_F1 = -C1 (the
  estimated actuator fault is cancelled, the matching condition holds since
  the fault enters through B) and K_F2 = 0 (a sensor fault never enters the
  dynamics). Then F drops out of the tracking dynamics:
      e'     = (A + B K_e) e - B K e_hat + E_e v,
      e_hat' = (A_bar - L C_bar) e_hat + E v,
  and the performance output is z = [Q1^1/2 e; Q2^1/2 e_hat; R^1/2 u_net] with
  u_net = u + f1 = K_e e - K e_hat, the effort spent beyond cancelling the
  fault (K_tilde = [K_e, -K] acting on x_tilde = [e; e_hat]).
* With V = e' P1 e + e_hat' P2 e_hat the Riccati-like inequality
      Q + P A_t + A_t' P + K_t' R K_t + P G G' P / rho^2 <= -margin I
  gives V' + z'z <= rho^2 v'v, i.e. performance (20). Young's inequality on its
  off-diagonal block splits it into two LMIs solved in sequence: K from an LMI in
  W1 = P1^-1, Y1 = K_e W1; then L from an LMI in P2, Y2 = P2 L with K fixed,
  minimising rho^2.

The modules: core/lmi.py builds the models and the two LMIs, this module
solves them (and bisects rho where step 1 depends on it), core/verification.py
checks every solution before it is returned (closed-loop eigenvalues, the
unsplit inequality at the solution, the H-infinity norm from v to z computed
independently by hinf.py), core/decomposition.py solves eq. (29) per DOF.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import cvxpy as cp
import numpy as np

from .augmented_system import AugmentedSystem
from .lmi import MARGIN, controller_lmi, derivative_coordinates, fault_cancelling_gain, noise_matrix, observer_lmi
from .verification import verify_result

#: Solvers tried, in order, after the requested one.
FALLBACK_SOLVERS = ("SCS",)
#: Settings per cvxpy solver (others run at their defaults). SCS: its tightest practical accuracy. SDPA
#: (sdpa-python): lambdaStar is the initial point lambda* I; at the default 1e2, far below these solutions'
#: scale (P2 and Y2 = P2 L reach 1e3), SDPA declares the biped observer LMI infeasible. 1e4 is SDPA's own
#: "stable" preset. epsilonStar is SDPA's optimality test only, |objP - objD| / max(1, mean |obj|) <=
#: epsilonStar (the feasibility tolerance epsilonDash stays 1e-7): at the default 1e-7 the Cholesky
#: factorisation of the Schur complement breaks down one iteration short of it (relative gap 2e-7) and the
#: status is optimal_inaccurate. One thread: the problems are tiny. docs/control.md, "Solver".
SOLVER_OPTIONS = {
    "SCS": {"eps": 1e-9, "max_iters": 200000},
    "SDPA": {"lambdaStar": 1e4, "epsilonStar": 1e-5, "numThreads": 1},
}


class InfeasibleSynthesisError(ValueError):
    """No gains satisfy the LMIs (or the solver failed); the message names the step and the cause."""


@dataclass(frozen=True)
class SynthesisOptions:
    """How the LMIs are posed and solved, beside the weights and rho (the same for a full and a per-DOF design).

    ``measurement_noise`` (scalar or one per row of C) scales the noise channel y = C_bar x_bar + D eta that keeps
    the observer gain finite; smaller gives faster fault estimates and a larger L. ``observer_pole_radius``
    (rad/s): the disk that must hold every observer pole; without it the LMI leaves the directions that do not set
    the worst case free and the solver returns poles at 1e4-1e5 rad/s that no sampled implementation can realise
    (choose it below the control rate's Nyquist frequency, e.g. 0.2 pi / dt). ``observer_decay_rate`` beta > 0
    asks every observer pole to have real part <= -beta: the H-infinity objective alone leaves the fault
    estimate's poles at a few rad/s, too slow for faults that change faster (docs/control.md).
    ``coupling_weight`` is the Young weight alpha splitting the off-diagonal block. ``solver`` is the cvxpy SDP
    solver (SCS is tried if it fails numerically); ``verify`` runs core/verification.py on the result.
    """

    solver: str = "CLARABEL"
    measurement_noise: float | tuple = 1e-2
    coupling_weight: float = 1.0
    observer_pole_radius: float = 100.0
    margin: float = MARGIN
    verify: bool = True
    observer_decay_rate: float = 0.0


@dataclass
class SynthesisResult:
    K: np.ndarray  # m x N, u_fb = K x_hat (eq. (18)); K = [K_I K_P K_D K_F1 K_F2]
    L: np.ndarray  # N x l, observer gain of eq. (17)
    rho: float  # certified attenuation level of (20)
    hinf_norm: float  # independently computed ||T_{v -> z}||_inf (Hamiltonian bisection)
    closed_loop_eigs: np.ndarray  # eigenvalues of the stabilised loop [e; e_hat] (fault modes excluded: exogenous)
    lmi_residual: float  # largest eigenvalue of the unsplit Riccati-like inequality at the solution (< 0)
    solver: str
    solve_time_s: float  # time inside the SDP solves (cvxpy compile + solver)
    status: str
    P1: np.ndarray = None
    P2: np.ndarray = None
    hinf_sweep_peak: float = float("nan")  # dense-sweep lower bound, cross-check of hinf_norm
    verify_time_s: float = float("nan")
    total_time_s: float = float("nan")
    Q1: np.ndarray = None
    Q2: np.ndarray = None
    R: np.ndarray = None
    coupling_weight: float = SynthesisOptions.coupling_weight
    margin: float = MARGIN
    measurement_noise: np.ndarray = None
    observer_pole_radius: float = SynthesisOptions.observer_pole_radius
    observer_decay_rate: float = 0.0
    rho_per_dof: np.ndarray = None  # set by decomposition.synthesize_decomposed
    details: dict = field(default_factory=dict)

    @property
    def K_plant(self) -> np.ndarray:
        """[K_I K_P K_D]: the PID part of K acting on e = [int e; e; de]."""
        return self.K[:, : 3 * self.K.shape[0]]


def solved_result(K, L, L_model, rho, P1, P2, Q1, Q2, R, noise, solver: str, solve_time_s: float, options, **extra):
    """The SynthesisResult of solved gains (before verification), for a full or a reassembled per-DOF design."""
    result = SynthesisResult(
        K=K,
        L=L,
        rho=float(rho),
        hinf_norm=float("nan"),
        closed_loop_eigs=np.array([]),
        lmi_residual=float("nan"),
        solver=solver,
        solve_time_s=solve_time_s,
        status="solved",
        P1=P1,
        P2=P2,
        Q1=Q1,
        Q2=Q2,
        R=R,
        coupling_weight=options.coupling_weight,
        margin=options.margin,
        measurement_noise=np.array(noise, dtype=float),
        observer_pole_radius=float(options.observer_pole_radius),
        observer_decay_rate=float(options.observer_decay_rate),
        **extra,
    )
    result.details["L_derivative_coordinates"] = L_model
    return result


def _weights(aug: AugmentedSystem, Q1, Q2, R):
    n_e = 3 * aug.n_dof
    Q1 = np.eye(n_e) if Q1 is None else np.atleast_2d(np.asarray(Q1, dtype=float))
    if Q1.shape == (aug.n_states, aug.n_states):
        fault_weight = Q1.copy()
        fault_weight[aug.plant, aug.plant] = 0.0
        if np.any(fault_weight != 0):
            raise InfeasibleSynthesisError(
                "Q1 weights fault states: the fault-model modes are at eigenvalue 0 and no K moves them, "
                "so their H-infinity attenuation is unachievable; give Q1 on e = [int e; e; de] only (3n x 3n)"
            )
        Q1 = Q1[aug.plant, aug.plant]
    Q2 = np.eye(aug.n_states) if Q2 is None else np.atleast_2d(np.asarray(Q2, dtype=float))
    R = np.eye(aug.n_inputs) if R is None else np.atleast_2d(np.asarray(R, dtype=float))
    for name, matrix, size, strict in (
        ("Q1", Q1, n_e, False),
        ("Q2", Q2, aug.n_states, True),
        ("R", R, aug.n_inputs, True),
    ):
        if matrix.shape != (size, size):
            raise ValueError(f"{name} must be {size} x {size}, got {matrix.shape}")
        if not np.allclose(matrix, matrix.T):
            raise ValueError(f"{name} must be symmetric")
        smallest = np.min(np.linalg.eigvalsh(matrix))
        if smallest < 0 or (strict and smallest <= 0):
            raise ValueError(
                f"{name} must be positive {'definite' if strict else 'semidefinite'} (min eigenvalue {smallest:.3g})"
            )
    return Q1, Q2, R


def _solve(problem: cp.Problem, solver: str, step: str) -> tuple[str, float]:
    """Solve with the named solver, then the fallbacks; return (solver used, seconds).

    A fallback runs only when the named solver fails numerically (an error or an
    inaccurate status), never after it certifies infeasibility: the bisection on
    rho meets infeasible levels on purpose, and SCS at eps = 1e-9 would spend
    seconds to minutes on each.
    """
    errors = []
    start = time.perf_counter()
    for name in (solver,) + tuple(s for s in FALLBACK_SOLVERS if s != solver):
        try:
            problem.solve(solver=name, **SOLVER_OPTIONS.get(name, {}))
        except cp.error.SolverError as exc:
            errors.append(f"{name}: {exc}")
            continue
        if problem.status == cp.OPTIMAL:
            return name, time.perf_counter() - start
        errors.append(f"{name}: status {problem.status}")
        if problem.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE, cp.UNBOUNDED):
            break  # (near-)certified infeasible: another solver would only spend time confirming it
    raise InfeasibleSynthesisError(f"{step}: no solver found a solution ({'; '.join(errors)})")


def synthesize(
    aug: AugmentedSystem, Q1=None, Q2=None, R=None, rho=None, options: SynthesisOptions | None = None, **overrides
) -> SynthesisResult:
    """Gains K, L meeting performance (20) on closed loop (19) at level rho (None: minimise rho).

    Q1 (3n x 3n, on e = [int e; e; de]; an N x N Q1 is accepted if its fault
    blocks are zero), Q2 (N x N, on e_hat in window coordinates) and R (m x m, on
    u_net) default to identities. ``options`` (SynthesisOptions) poses and solves
    the LMIs; keyword ``overrides`` replace single fields of it
    (``synthesize(aug, solver="SDPA")``).

    Raises InfeasibleSynthesisError when the LMIs have no solution (e.g. the
    requested rho is too small) and SynthesisVerificationError when a solution
    fails the independent checks.
    """
    options = replace(options or SynthesisOptions(), **overrides)
    start = time.perf_counter()
    Q1, Q2, R = _weights(aug, Q1, Q2, R)
    D = noise_matrix(aug.n_outputs, options.measurement_noise)
    model = derivative_coordinates(aug)
    T = model.transform
    Q2_model = T.T @ Q2 @ T
    p = aug.plant
    A, B, G1 = aug.A[p, p], aug.B[p], aug.E[p]
    has_plant_disturbance = bool(np.any(G1 != 0))
    young_factor = 2.0 if has_plant_disturbance else 1.0  # P G G' P <= 2 diag(...) when G1 != 0
    alpha = float(options.coupling_weight)
    timing = {"solve": 0.0}
    solvers = []

    def solve(problem, step):
        used, seconds = _solve(problem, options.solver, step)
        timing["solve"] += seconds
        solvers.append(used)

    def controller(rho2_target):
        inv_rho2 = young_factor / rho2_target if has_plant_disturbance else 0.0
        problem, solution = controller_lmi(A, B, G1, Q1, R, alpha, inv_rho2, options.margin)
        solve(problem, "step 1 (controller LMI in W1, Y1)")
        K_e, P1 = solution()
        K = fault_cancelling_gain(aug, K_e)
        return K, P1, -(P1 @ B @ K + K_e.T @ R @ K)

    def observer(K, coupling, rho2_bound):
        problem, solution = observer_lmi(
            model,
            K,
            coupling,
            Q2_model,
            R,
            D,
            alpha,
            young_factor,
            rho2_bound,
            options.observer_pole_radius,
            options.observer_decay_rate,
            options.margin,
        )
        solve(problem, "step 2 (observer LMI in P2, Y2)")
        return solution()

    def two_steps(rho2_target):
        """Both steps at one level rho (step 1 needs it when v reaches the plant block directly)."""
        K, P1, coupling = controller(rho2_target)
        L_model, P2, _ = observer(K, coupling, rho2_target)
        return K, L_model, P1, P2, rho2_target

    if not has_plant_disturbance:
        # Step 1 does not involve rho: minimise rho^2 in step 2 directly (bounded by the requested rho).
        K, P1, coupling = controller(None)
        try:
            L_model, P2, rho2 = observer(K, coupling, None if rho is None else float(rho) ** 2)
        except InfeasibleSynthesisError as exc:
            if rho is None:
                raise
            raise InfeasibleSynthesisError(f"rho = {rho:g} is not achievable with these weights: {exc}") from exc
    elif rho is not None:
        try:
            K, L_model, P1, P2, rho2 = two_steps(float(rho) ** 2)
        except InfeasibleSynthesisError as exc:
            raise InfeasibleSynthesisError(f"rho = {rho:g} is not achievable with these weights: {exc}") from exc
    else:
        K, L_model, P1, P2, rho2 = _bisect_rho(two_steps)
    result = solved_result(
        K,
        T @ L_model,
        L_model,
        np.sqrt(rho2),
        P1,
        P2,
        Q1,
        Q2,
        R,
        np.diag(D),
        "+".join(sorted(set(solvers))),
        timing["solve"],
        options,
    )
    if options.verify:
        verify_result(aug, result)
    result.total_time_s = time.perf_counter() - start
    return result


def _bisect_rho(two_steps, rel_tol: float = 1e-3):
    """Smallest rho^2 for which both steps are feasible (plant disturbance case: step 1 depends on rho)."""
    upper, solution = 1.0, None
    while solution is None:
        try:
            solution = two_steps(upper)
        except InfeasibleSynthesisError:
            upper *= 10.0
            if upper > 1e12:
                raise
    lower = 0.0
    while upper - lower > rel_tol * upper:
        middle = 0.5 * (lower + upper) if lower > 0 else upper / 10.0
        try:
            solution, upper = two_steps(middle), middle
        except InfeasibleSynthesisError:
            lower = middle
    return solution
