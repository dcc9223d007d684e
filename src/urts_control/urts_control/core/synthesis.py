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

Every solution is verified before it is returned: closed-loop eigenvalues,
the unsplit inequality's largest eigenvalue at the solution, and the
H-infinity norm from v to z computed independently (hinf.py).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
from scipy.linalg import sqrtm

from .augmented_system import AugmentedSystem, agent_error_system
from .hinf import hinf_norm
from .smoothing_model import taylor_fault_model

#: Strictness of both LMIs: each is required <= -MARGIN * I, far above the
#: solvers' 1e-8 feasibility tolerance.
MARGIN = 1e-4
#: Relative tolerance on "independent H-infinity norm <= rho".
HINF_RTOL = 1e-4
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
#: Young weight alpha splitting the off-diagonal block (docs/control.md).
DEFAULT_COUPLING_WEIGHT = 1.0
#: Radius (rad/s) of the disk that must hold every observer pole. Without it the
#: LMI leaves the directions that do not set the worst case free, and the
#: solver returns observer poles at 1e4-1e5 rad/s that no sampled
#: implementation can realise. Choose it below the control rate's Nyquist
#: frequency (e.g. 0.2 pi / dt).
DEFAULT_OBSERVER_POLE_RADIUS = 100.0
#: Measurement-noise scale sigma of y = C_bar x_bar + sigma eta (same units as y).
DEFAULT_MEASUREMENT_NOISE = 1e-2


class InfeasibleSynthesisError(ValueError):
    """No gains satisfy the LMIs (or the solver failed); the message names the step and the cause."""


class SynthesisVerificationError(RuntimeError):
    """The solver returned gains that fail the independent checks; they are not returned."""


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
    coupling_weight: float = DEFAULT_COUPLING_WEIGHT
    margin: float = MARGIN
    measurement_noise: np.ndarray = None
    observer_pole_radius: float = DEFAULT_OBSERVER_POLE_RADIUS
    observer_decay_rate: float = 0.0
    rho_per_dof: np.ndarray = None  # set by synthesize_decomposed
    details: dict = field(default_factory=dict)

    @property
    def K_plant(self) -> np.ndarray:
        """[K_I K_P K_D]: the PID part of K acting on e = [int e; e; de]."""
        return self.K[:, : 3 * self.K.shape[0]]


# ------------------------------------------------------------------ models


@dataclass(frozen=True)
class DesignModel:
    """(A_bar, B_bar, C_bar, E) in some coordinates of x_bar, with the plant block first."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    E: np.ndarray
    plant: slice
    transform: np.ndarray  # x_bar = transform @ (these coordinates)

    @property
    def n_states(self) -> int:
        return self.A.shape[0]


def derivative_coordinates(aug: AugmentedSystem) -> DesignModel:
    """Eq. (16) with each fault window F replaced by psi = [f, f', ...] (F = T psi, smoothing_model).

    The plant block is untouched; the fault blocks become exact shift chains and
    the residual directions are computed in rational arithmetic, so the LMIs see
    well-scaled data instead of the 1/h^m spread of the window coordinates.
    """
    A, C, E = aug.A.copy(), aug.C.copy(), aug.E.copy()
    transform = np.eye(aug.n_states)
    blocks = []
    if aug.actuator_faults:
        blocks.append((aug.f1, aug.n_dof, aug.p1))
    if aug.n_sensor_faults:
        blocks.append((aug.f2, aug.n_sensor_faults, aug.p2))
    for rows, n_f, p in blocks:
        shift, _, residual, window_transform = taylor_fault_model(n_f, p, aug.h)
        A[rows, rows] = shift
        # The coupling B C1 and the sensor placement C2 read f = F[first block] = psi[first block]: unchanged.
        columns = np.flatnonzero(np.any(aug.E[rows] != 0, axis=0))
        E[rows] = 0.0
        E[rows, columns[0] : columns[-1] + 1] = residual
        transform[rows, rows] = window_transform
    return DesignModel(A=A, B=aug.B, C=C, E=E, plant=aug.plant, transform=transform)


def window_coordinates(aug: AugmentedSystem) -> DesignModel:
    return DesignModel(A=aug.A, B=aug.B, C=aug.C, E=aug.E, plant=aug.plant, transform=np.eye(aug.n_states))


# ------------------------------------------------------------------ closed loop


def fault_cancelling_gain(aug: AugmentedSystem, K_plant: np.ndarray) -> np.ndarray:
    """Full K = [K_e, K_F1 = -C1, K_F2 = 0] from the PID block K_e (m x 3n).

    The same K in window and derivative coordinates, since C1 T = C1.
    """
    K = np.zeros((aug.n_inputs, aug.n_states))
    K[:, aug.plant] = K_plant
    if aug.actuator_faults:
        K[:, aug.f1] = -aug.C1
    return K


def noise_matrix(n_outputs: int, measurement_noise) -> np.ndarray:
    """D = diag(sigma): y = C_bar x_bar + D eta, eta the (unit-weighted) measurement noise channel."""
    sigma = np.broadcast_to(np.asarray(measurement_noise, dtype=float), (n_outputs,))
    if np.any(sigma <= 0):
        raise ValueError(
            "measurement_noise must be positive: without it the minimal rho is approached only as L -> inf"
        )
    return np.diag(sigma)


def closed_loop(model, K: np.ndarray, L: np.ndarray, Q1, Q2, R, D):
    """(A_t, G_t, C_z) of the stabilised loop x_t = [e; e_hat] driven by [v; eta], output z.

    This is closed loop (19) with the exogenous fault states removed (they do not
    reach e, e_hat or u_net once K_F1 = -C1 and K_F2 = 0):
        e'     = (A + B K_e) e - B K e_hat + E_e v
        e_hat' = (A_bar - L C_bar) e_hat + E v - L D eta
        z      = [Q1^1/2 e; Q2^1/2 e_hat; R^1/2 (K_e e - K e_hat)]
    ``model`` is an AugmentedSystem or a DesignModel (then Q2, K, L are in its coordinates).
    """
    p = model.plant
    A, B = model.A[p, p], model.B[p]
    K_e = K[:, p]
    n_e, N = A.shape[0], model.A.shape[0]
    A_t = np.block([[A + B @ K_e, -B @ K], [np.zeros((N, n_e)), model.A - L @ model.C]])
    n_eta = D.shape[1]
    G_t = np.block([[model.E[p], np.zeros((n_e, n_eta))], [model.E, -L @ D]])
    R_half = np.real(sqrtm(R))
    C_z = np.block(
        [
            [np.real(sqrtm(Q1)), np.zeros((n_e, N))],
            [np.zeros((N, n_e)), np.real(sqrtm(Q2))],
            [R_half @ K_e, -R_half @ K],
        ]
    )
    return A_t, G_t, C_z


def full_closed_loop(aug: AugmentedSystem, K: np.ndarray, L: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed loop (19) in x_tilde = [x_bar; e_hat] with u = K x_hat: (A_tilde, G_tilde) for v.

    G_tilde = [E; E]: v drives the plant block and the estimation-error block.
    """
    N = aug.n_states
    A_tilde = np.block([[aug.A + aug.B @ K, -aug.B @ K], [np.zeros((N, N)), aug.A - L @ aug.C]])
    return A_tilde, np.vstack([aug.E, aug.E])


def riccati_residual(model, K, L, P1, P2, rho, Q1, Q2, R, D) -> float:
    """Largest eigenvalue of Q + P A_t + A_t' P + K_t' R K_t + P G G' P / rho^2 (unsplit), P = diag(P1, P2)."""
    A_t, G_t, C_z = closed_loop(model, K, L, Q1, Q2, R, D)
    n_e = P1.shape[0]
    P = np.zeros_like(A_t)
    P[:n_e, :n_e], P[n_e:, n_e:] = P1, P2
    PG = P @ G_t
    M = C_z.T @ C_z + P @ A_t + A_t.T @ P + PG @ PG.T / rho**2
    return float(np.max(np.linalg.eigvalsh(0.5 * (M + M.T))))


# ------------------------------------------------------------------ the two LMIs


def _sym(expr):
    return 0.5 * (expr + expr.T)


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


def _controller_lmi(A, B, G1, Q1, R, alpha, inv_rho2, solver, margin):
    """Step 1: K_e from the LMI in W1 = P1^-1, Y1 = K_e W1 (minimise trace P1).

    A W1 + B Y1 + (.)' + c G1 G1'/rho^2 + W1 (Q1 + alpha I) W1 + Y1' R Y1 <= -margin I,
    written as a Schur complement; Z >= W1^-1 bounds trace(P1).
    """
    n_e, m = B.shape
    W1 = cp.Variable((n_e, n_e), symmetric=True)
    Y1 = cp.Variable((m, n_e))
    Z = cp.Variable((n_e, n_e), symmetric=True)
    Q_half = np.real(sqrtm(Q1 + alpha * np.eye(n_e)))
    R_half = np.real(sqrtm(R))
    core = A @ W1 + B @ Y1 + (A @ W1 + B @ Y1).T + inv_rho2 * (G1 @ G1.T) + margin * np.eye(n_e)
    lmi = cp.bmat(
        [
            [core, W1 @ Q_half, Y1.T @ R_half],
            [Q_half @ W1, -np.eye(n_e), np.zeros((n_e, m))],
            [R_half @ Y1, np.zeros((m, n_e)), -np.eye(m)],
        ]
    )
    trace_bound = cp.bmat([[Z, np.eye(n_e)], [np.eye(n_e), W1]])
    problem = cp.Problem(cp.Minimize(cp.trace(Z)), [_sym(lmi) << 0, W1 >> margin * np.eye(n_e), _sym(trace_bound) >> 0])
    used, seconds = _solve(problem, solver, "step 1 (controller LMI in W1, Y1)")
    W1_value = 0.5 * (W1.value + W1.value.T)
    return Y1.value @ np.linalg.inv(W1_value), np.linalg.inv(W1_value), used, seconds


def _observer_lmi(
    model, K, coupling, Q2, R, D, alpha, young_factor, rho2_bound, pole_radius, decay_rate, solver, margin
):
    """Step 2: L from the LMI in P2, Y2 = P2 L with K fixed.

    P2 A_bar - Y2 C_bar + (.)' + Q2 + K'RK + S'S/alpha
        + c [P2 E, -Y2 D][P2 E, -Y2 D]' / rho^2 <= -margin I,
    with S = -(P1 B K + K_e' R K) the off-diagonal block, and the disk
    [[-r P2, P2 A_bar - Y2 C_bar], [*, -r P2]] <= 0 placing every observer pole
    within radius r (quadratic D-stability with the same P2), and, when
    ``decay_rate`` beta > 0, P2 (A_bar - L C_bar) + (.)' + 2 beta P2 <= 0, which
    puts them left of -beta (Chilali and Gahinet's half-plane region).
    Minimises rho^2, subject to rho^2 <= rho2_bound when one is given.
    """
    N, l = model.A.shape[0], model.C.shape[0]
    n_v = model.E.shape[1]
    P2 = cp.Variable((N, N), symmetric=True)
    Y2 = cp.Variable((N, l))
    gamma = cp.Variable(nonneg=True)
    fixed = Q2 + K.T @ R @ K + coupling.T @ coupling / alpha + margin * np.eye(N)
    injected = P2 @ model.A - Y2 @ model.C
    lmi = cp.bmat(
        [
            [injected + injected.T + fixed, P2 @ model.E, -Y2 @ D],
            [model.E.T @ P2, -(gamma / young_factor) * np.eye(n_v), np.zeros((n_v, D.shape[1]))],
            [-(Y2 @ D).T, np.zeros((D.shape[1], n_v)), -(gamma / young_factor) * np.eye(D.shape[1])],
        ]
    )
    disk = cp.bmat([[-pole_radius * P2, injected], [injected.T, -pole_radius * P2]])
    constraints = [_sym(lmi) << 0, _sym(disk) << 0, P2 >> margin * np.eye(N)]
    if decay_rate > 0:
        constraints.append(_sym(injected + injected.T + 2.0 * decay_rate * P2) << 0)
    if rho2_bound is not None:
        constraints.append(gamma <= rho2_bound)
    problem = cp.Problem(cp.Minimize(gamma), constraints)
    used, seconds = _solve(problem, solver, "step 2 (observer LMI in P2, Y2)")
    P2_value = 0.5 * (P2.value + P2.value.T)
    return np.linalg.solve(P2_value, Y2.value), P2_value, float(gamma.value), used, seconds


# ------------------------------------------------------------------ public API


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


def synthesize(
    aug: AugmentedSystem,
    Q1=None,
    Q2=None,
    R=None,
    rho=None,
    solver: str = "CLARABEL",
    measurement_noise=DEFAULT_MEASUREMENT_NOISE,
    coupling_weight: float = DEFAULT_COUPLING_WEIGHT,
    observer_pole_radius: float = DEFAULT_OBSERVER_POLE_RADIUS,
    margin: float = MARGIN,
    verify: bool = True,
    observer_decay_rate: float = 0.0,
) -> SynthesisResult:
    """Gains K, L meeting performance (20) on closed loop (19) at level rho (None: minimise rho).

    Q1 (3n x 3n, on e = [int e; e; de]; an N x N Q1 is accepted if its fault
    blocks are zero), Q2 (N x N, on e_hat in window coordinates) and R (m x m, on
    u_net) default to identities. ``measurement_noise`` (scalar or one per row
    of C) scales the noise channel y = C_bar x_bar + D eta that keeps the
    observer gain finite. ``observer_decay_rate`` beta > 0 asks every observer
    pole to have real part <= -beta: the H-infinity objective alone leaves the
    fault estimate's poles at a few rad/s, too slow for faults that change
    faster (docs/control.md). ``solver`` is the cvxpy SDP solver (CLARABEL; SCS is
    tried if it fails).

    Raises InfeasibleSynthesisError when the LMIs have no solution (e.g. the
    requested rho is too small) and SynthesisVerificationError when a solution
    fails the independent checks.
    """
    start = time.perf_counter()
    Q1, Q2, R = _weights(aug, Q1, Q2, R)
    D = noise_matrix(aug.n_outputs, measurement_noise)
    model = derivative_coordinates(aug)
    T = model.transform
    Q2_model = T.T @ Q2 @ T
    p = aug.plant
    A, B, G1 = aug.A[p, p], aug.B[p], aug.E[p]
    has_plant_disturbance = bool(np.any(G1 != 0))
    young_factor = 2.0 if has_plant_disturbance else 1.0  # P G G' P <= 2 diag(...) when G1 != 0
    alpha = float(coupling_weight)
    timing = {"solve": 0.0}
    solvers = []

    def controller(rho2_target):
        inv_rho2 = young_factor / rho2_target if has_plant_disturbance else 0.0
        K_e, P1, used, seconds = _controller_lmi(A, B, G1, Q1, R, alpha, inv_rho2, solver, margin)
        timing["solve"] += seconds
        solvers.append(used)
        K = fault_cancelling_gain(aug, K_e)
        return K, P1, -(P1 @ B @ K + K_e.T @ R @ K)

    def observer(K, coupling, rho2_bound):
        L_model, P2, rho2, used, seconds = _observer_lmi(
            model,
            K,
            coupling,
            Q2_model,
            R,
            D,
            alpha,
            young_factor,
            rho2_bound,
            observer_pole_radius,
            observer_decay_rate,
            solver,
            margin,
        )
        timing["solve"] += seconds
        solvers.append(used)
        return L_model, P2, rho2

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
    result = SynthesisResult(
        K=K,
        L=T @ L_model,
        rho=float(np.sqrt(rho2)),
        hinf_norm=float("nan"),
        closed_loop_eigs=np.array([]),
        lmi_residual=float("nan"),
        solver="+".join(sorted(set(solvers))),
        solve_time_s=timing["solve"],
        status="solved",
        P1=P1,
        P2=P2,
        Q1=Q1,
        Q2=Q2,
        R=R,
        coupling_weight=alpha,
        margin=margin,
        measurement_noise=np.diag(D).copy(),
        observer_pole_radius=float(observer_pole_radius),
        observer_decay_rate=float(observer_decay_rate),
    )
    result.details["L_derivative_coordinates"] = L_model
    if verify:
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


def verify_result(aug: AugmentedSystem, result: SynthesisResult) -> SynthesisResult:
    """Fill in and enforce the independent checks; raise SynthesisVerificationError on failure.

    Eigenvalues and the H-infinity norm are computed in the window coordinates of
    the contract (independently of the derivative coordinates the LMIs used);
    the Riccati-like residual is evaluated where P2 lives, in derivative
    coordinates (a congruence, so its sign is coordinate-free).
    """
    start = time.perf_counter()
    D = np.diag(result.measurement_noise)
    A_t, G_t, C_z = closed_loop(aug, result.K, result.L, result.Q1, result.Q2, result.R, D)
    result.closed_loop_eigs = np.linalg.eigvals(A_t)
    model = derivative_coordinates(aug)
    T = model.transform
    result.lmi_residual = riccati_residual(
        model,
        result.K,
        result.details["L_derivative_coordinates"],
        result.P1,
        result.P2,
        result.rho,
        result.Q1,
        T.T @ result.Q2 @ T,
        result.R,
        D,
    )
    failures = []
    if np.max(result.closed_loop_eigs.real) >= 0:
        failures.append(f"closed loop not Hurwitz (max real part {np.max(result.closed_loop_eigs.real):.3g})")
    if min(np.min(np.linalg.eigvalsh(result.P1)), np.min(np.linalg.eigvalsh(result.P2))) <= 0:
        failures.append("P1 or P2 not positive definite")
    if result.observer_decay_rate > 0:
        slowest = np.max(np.linalg.eigvals(aug.A - result.L @ aug.C).real)
        if slowest > -result.observer_decay_rate * (1 - 1e-6):
            failures.append(
                f"an observer pole has real part {slowest:.4g} > -{result.observer_decay_rate:g} (the asked decay rate)"
            )
    if result.lmi_residual >= 0:
        failures.append(f"Riccati-like inequality violated at the solution (max eigenvalue {result.lmi_residual:.3g})")
    if not failures:
        norm = hinf_norm(A_t, G_t, C_z, rtol=HINF_RTOL / 10)
        result.hinf_norm, result.hinf_sweep_peak = norm.value, norm.sweep_peak
        result.details["peak_frequency_rad_s"] = norm.peak_frequency
        if norm.value > result.rho * (1 + HINF_RTOL):
            failures.append(f"independent H-infinity norm {norm.value:.6g} exceeds rho = {result.rho:.6g}")
    result.verify_time_s = time.perf_counter() - start
    if failures:
        result.status = "verification failed"
        raise SynthesisVerificationError("; ".join(failures))
    result.status = "verified"
    return result


# ------------------------------------------------------------------ decomposition, eq. (29) and Remark 5


@dataclass(frozen=True)
class DofBlock:
    """Where DOF i's subsystem (29) sits in the full system: index arrays into x_bar, y, u, v, and its own (16)."""

    states: np.ndarray
    outputs: np.ndarray
    inputs: np.ndarray
    disturbances: np.ndarray
    subsystem: AugmentedSystem


def dof_blocks(aug: AugmentedSystem) -> list:
    """Split eq. (16) into n per-DOF subsystems (29), each an eq. (16) with n_dof = 1.

    With C = C0 (x) I_n, A = A0 (x) I_n, B = B0 (x) I_n and an actuator fault on
    every input, the full system is a permutation of block-diag(subsystem_i):
    DOF i owns [int e_i, e_i, de_i], its F1 window and the F2 windows of its own
    faulted rows. Sensor fault rows need not be the same for every DOF (the
    paper's "alike" case is the one where they are; then the permutation is the
    Kronecker reassembly of Remark 5). The split is checked, not assumed: the
    permuted matrices must equal the subsystems' with nothing coupling blocks.
    """
    n = aug.n_dof
    fault_rows = list(aug.sensor_fault_rows)
    n_f2 = len(fault_rows)
    blocks = []
    for i in range(n):
        own_rows = [r for r in fault_rows if r % n == i]
        sub = agent_error_system(1, aug.C0, aug.p1, aug.p2, aug.h, aug.actuator_faults, tuple(r // n for r in own_rows))
        states = [i, n + i, 2 * n + i]
        if aug.actuator_faults:
            states += [aug.f1.start + k * n + i for k in range(aug.p1)]
        if own_rows:
            channels = [fault_rows.index(r) for r in own_rows]
            states += [aug.f2.start + k * n_f2 + c for k in range(aug.p2) for c in channels]
        # v = [f1^(p1) (n) ; f2^(p2) (n_f2)] for ftc, [d3 (n)] for the baseline: DOF i's first column is i
        disturbances = [i] + [n + fault_rows.index(r) for r in own_rows]
        block = DofBlock(
            np.array(states), np.arange(aug.C0.shape[0]) * n + i, np.array([i]), np.array(disturbances), sub
        )
        _check_block(aug, block)
        blocks.append(block)
    covered = np.sort(np.concatenate([b.states for b in blocks]))
    if not np.array_equal(covered, np.arange(aug.n_states)):
        raise ValueError("per-DOF blocks do not partition the augmented state")
    return blocks


def _check_block(aug: AugmentedSystem, block: DofBlock) -> None:
    s, o, u, v, sub = block.states, block.outputs, block.inputs, block.disturbances, block.subsystem
    others = np.setdiff1d(np.arange(aug.n_states), s)
    for name, full, own in (
        ("A", aug.A[np.ix_(s, s)], sub.A),
        ("B", aug.B[np.ix_(s, u)], sub.B),
        ("C", aug.C[np.ix_(o, s)], sub.C),
        ("E", aug.E[np.ix_(s, v)], sub.E),
    ):
        if full.shape != own.shape or not np.allclose(full, own, rtol=0, atol=1e-12):
            raise ValueError(f"DOF block does not reproduce the per-DOF subsystem's {name}: eq. (29) does not apply")
    if np.any(aug.A[np.ix_(s, others)]) or np.any(aug.A[np.ix_(others, s)]) or np.any(aug.C[np.ix_(o, others)]):
        raise ValueError("the DOFs are coupled in A_bar or C_bar: the system does not split into (29)")


def _blockwise(blocks, pieces, rows_of, columns_of, shape):
    """Place per-DOF matrices at (rows_of(block), columns_of(block)) of a zero matrix (the reassembly)."""
    out = np.zeros(shape)
    for block, piece in zip(blocks, pieces):
        out[np.ix_(rows_of(block), columns_of(block))] = piece
    return out


def synthesize_decomposed(
    aug: AugmentedSystem,
    Q1_per_dof=None,
    Q2_per_dof=None,
    R_per_dof=None,
    rho_per_dof=None,
    solver: str = "CLARABEL",
    measurement_noise=DEFAULT_MEASUREMENT_NOISE,
    coupling_weight: float = DEFAULT_COUPLING_WEIGHT,
    observer_pole_radius: float = DEFAULT_OBSERVER_POLE_RADIUS,
    margin: float = MARGIN,
    reuse_identical: bool = True,
    verify: bool = True,
    observer_decay_rate: float = 0.0,
) -> SynthesisResult:
    """Eq. (29) / Remark 5: n small syntheses, one per DOF, reassembled into K, L of the full system.

    Each DOF i has its own Q1_i (3 x 3), Q2_i, R_i (1 x 1) and rho_i (None:
    minimise), defaulting to identities and minimisation. Because the full
    closed loop is a permutation of block-diag(closed loop_i) and the weights
    are block diagonal, its H-infinity norm is max_i ||T_i||_inf <= max_i rho_i,
    and P = block-diag(P_i) satisfies the full Riccati-like inequality at
    rho = max_i rho_i. The assembled result is verified on the full system like
    a full synthesis (independent H-infinity norm, eigenvalues, residual).

    ``reuse_identical``: DOFs whose subsystem and weights are identical share one
    solve (their LMIs are the same problem). ``measurement_noise`` is a scalar
    or one value per row of C.
    """
    start = time.perf_counter()
    blocks = dof_blocks(aug)
    n = aug.n_dof

    def per_dof(values, name, default):
        if values is None:
            return [default(b) for b in blocks]
        if len(values) != n:
            raise ValueError(f"{name} needs one entry per DOF ({n}), got {len(values)}")
        return list(values)

    Q1s = [np.atleast_2d(np.asarray(q, dtype=float)) for q in per_dof(Q1_per_dof, "Q1_per_dof", lambda b: np.eye(3))]
    Q2s = [
        np.atleast_2d(np.asarray(q, dtype=float)) * (np.eye(b.subsystem.n_states) if np.size(q) == 1 else 1.0)
        for q, b in zip(per_dof(Q2_per_dof, "Q2_per_dof", lambda b: 1.0), blocks)
    ]
    Rs = [np.atleast_2d(np.asarray(r, dtype=float)) for r in per_dof(R_per_dof, "R_per_dof", lambda b: np.eye(1))]
    rhos = per_dof(rho_per_dof, "rho_per_dof", lambda b: None)
    noise = np.broadcast_to(np.asarray(measurement_noise, dtype=float), (aug.n_outputs,))

    solved, solve_count = {}, [0]

    def solve_all(levels):
        results = []
        for i, block in enumerate(blocks):
            sub = block.subsystem
            key = (
                sub.sensor_fault_rows,
                Q1s[i].tobytes(),
                Q2s[i].tobytes(),
                Rs[i].tobytes(),
                levels[i],
                noise[block.outputs].tobytes(),
            )
            if not (reuse_identical and key in solved):
                try:
                    solved[key] = synthesize(
                        sub,
                        Q1s[i],
                        Q2s[i],
                        Rs[i],
                        levels[i],
                        solver,
                        noise[block.outputs],
                        coupling_weight,
                        observer_pole_radius,
                        margin,
                        verify,
                        observer_decay_rate,
                    )
                except InfeasibleSynthesisError as exc:
                    raise InfeasibleSynthesisError(f"DOF {i} subsystem (29): {exc}") from exc
                solve_count[0] += 1
            results.append(solved[key])
        return results

    results = solve_all(rhos)
    if rho_per_dof is None and any(np.any(b.subsystem.E[b.subsystem.plant] != 0) for b in blocks):
        # "Minimise rho" means the agent's rho, as in the full synthesis. Where step 1 depends on rho (a
        # disturbance on the plant block, the baseline), a DOF bisected to its own smaller rho_i gets a K at the
        # edge of feasibility, far more aggressive than the full design's (for the UAV, a position loop faster
        # than the attitude loop). Those DOFs are re-solved at the common level max_i rho_i.
        common = float(max(r.rho for r in results))
        results = solve_all([common if r.rho < common * (1 - 1e-9) else None for r in results])
    solves = solve_count[0]

    N, m, l = aug.n_states, aug.n_inputs, aug.n_outputs
    plant_of = lambda b: b.states[:3]  # noqa: E731 -- index helpers for the reassembly
    K = _blockwise(blocks, [r.K for r in results], lambda b: b.inputs, lambda b: b.states, (m, N))
    L = _blockwise(blocks, [r.L for r in results], lambda b: b.states, lambda b: b.outputs, (N, l))
    L_model = _blockwise(
        blocks,
        [r.details["L_derivative_coordinates"] for r in results],
        lambda b: b.states,
        lambda b: b.outputs,
        (N, l),
    )
    # P1 lives on e = [int e; e; de] (3n), indexed like the plant block of x_bar
    P1 = _blockwise(blocks, [r.P1 for r in results], plant_of, plant_of, (3 * n, 3 * n))
    P2 = _blockwise(blocks, [r.P2 for r in results], lambda b: b.states, lambda b: b.states, (N, N))
    Q1 = _blockwise(blocks, [r.Q1 for r in results], plant_of, plant_of, (3 * n, 3 * n))
    Q2 = _blockwise(blocks, [r.Q2 for r in results], lambda b: b.states, lambda b: b.states, (N, N))
    R = _blockwise(blocks, [r.R for r in results], lambda b: b.inputs, lambda b: b.inputs, (m, m))
    rho_i = np.array([r.rho for r in results])
    result = SynthesisResult(
        K=K,
        L=L,
        rho=float(np.max(rho_i)),
        hinf_norm=float("nan"),
        closed_loop_eigs=np.array([]),
        lmi_residual=float("nan"),
        solver="+".join(sorted({r.solver for r in results})),
        solve_time_s=float(sum(r.solve_time_s for r in solved.values())),
        status="solved",
        P1=P1,
        P2=P2,
        Q1=Q1,
        Q2=Q2,
        R=R,
        coupling_weight=coupling_weight,
        margin=margin,
        measurement_noise=noise.copy(),
        observer_pole_radius=float(observer_pole_radius),
        observer_decay_rate=float(observer_decay_rate),
        rho_per_dof=rho_i,
    )
    result.details.update(
        L_derivative_coordinates=L_model,
        subproblems_solved=solves,
        per_dof_hinf_norm=np.array([r.hinf_norm for r in results]),
    )
    if verify:
        verify_result(aug, result)
    result.total_time_s = time.perf_counter() - start
    return result
