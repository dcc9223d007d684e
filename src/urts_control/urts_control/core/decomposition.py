"""The per-DOF synthesis of eq. (29) and Remark 5: n small LMI problems instead of one large one.

With C = C0 (x) I_n, A = A0 (x) I_n, B = B0 (x) I_n and an actuator fault on every input, the augmented system
(16) is a permutation of block-diag(subsystem_i); each DOF is solved by core/synthesis.py on its own, the gains
are reassembled and the whole design is verified on the full system (core/verification.py).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from .augmented_system import AugmentedSystem, agent_error_system
from .synthesis import InfeasibleSynthesisError, SynthesisOptions, SynthesisResult, solved_result, synthesize
from .verification import verify_result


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
    options: SynthesisOptions | None = None,
    reuse_identical: bool = True,
    **overrides,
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
    solve (their LMIs are the same problem). ``options`` and its keyword
    ``overrides`` as for :func:`~.synthesis.synthesize`; its ``measurement_noise`` is
    a scalar or one value per row of C.
    """
    options = replace(options or SynthesisOptions(), **overrides)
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
    noise = np.broadcast_to(np.asarray(options.measurement_noise, dtype=float), (aug.n_outputs,))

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
                    own = replace(options, measurement_noise=tuple(noise[block.outputs]))
                    solved[key] = synthesize(sub, Q1s[i], Q2s[i], Rs[i], levels[i], own)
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
    result = solved_result(
        K,
        L,
        L_model,
        np.max(rho_i),
        P1,
        P2,
        Q1,
        Q2,
        R,
        noise,
        "+".join(sorted({r.solver for r in results})),
        float(sum(r.solve_time_s for r in solved.values())),
        options,
        rho_per_dof=rho_i,
    )
    result.details.update(subproblems_solved=solves, per_dof_hinf_norm=np.array([r.hinf_norm for r in results]))
    if options.verify:
        verify_result(aug, result)
    result.total_time_s = time.perf_counter() - start
    return result
