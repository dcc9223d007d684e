"""Fault-augmented error system of one agent, paper eqs. (16), (25)-(27).

Conventions (docs/control.md):

* per-DOF error state e_i = [int e_i, e_i, de_i/dt]; for n DOFs the plant error
  state is e = [int e (n); e (n); de (n)], so A = A0 (x) I_n, B = B0 (x) I_n and
  C = C0 (x) I_n (eqs. (25)-(27));
* augmented state x_bar = [e (3n); F1 (p1 n); F2 (p2 l_f)] (eq. (16)), each F
  stacking f(t), f(t-h), ..., f(t-(p-1)h) (eq. (14));
* x_bar' = A_bar x_bar + B_bar u_fb + E v,  y = C_bar x_bar, where the paper's
  v_bar = [0; v1; v2] of eq. (14) is E v with v = [f1^(p1); f2^(p2)], the faults'
  p-th derivatives: to leading order in h every residual eps_j of (13) is a
  fixed multiple of f^(p) (smoothing_model.residual_direction), so E has one
  column per fault channel, E = [0; r1 (x) I; r2 (x) I].

Assumption 4.1 (observability of (A_bar, C_bar)) is checked with the PBH test.
A_bar is block upper-triangular with nilpotent diagonal blocks (A0 (x) I_n and
the finite-difference models, see smoothing_model), so its only eigenvalue is
0 and the PBH rank test at 0 is necessary and sufficient.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import block_diag

from .smoothing_model import fault_disturbance, fault_model

#: Per-DOF error dynamics of eq. (25): e_i = [int e_i, e_i, de_i].
A0 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
B0 = np.array([[0.0], [0.0], [1.0]])
PLANT_STATE_NAMES = ("int_e", "e", "de")


class UnobservableError(ValueError):
    """Assumption 4.1 fails: (A_bar, C_bar) has a mode no measurement can see."""


@dataclass(frozen=True)
class AugmentedSystem:
    """Matrices of eq. (16) for an agent's error system and the index layout of x_bar."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    E: np.ndarray
    n_dof: int
    C0: np.ndarray
    p1: int
    p2: int
    h: float
    actuator_faults: bool
    sensor_fault_rows: tuple
    plant: slice
    f1: slice
    f2: slice
    state_labels: tuple = ()
    measurement_labels: tuple = ()

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.C.shape[0]

    @property
    def n_disturbances(self) -> int:
        return self.E.shape[1]

    @property
    def n_sensor_faults(self) -> int:
        return len(self.sensor_fault_rows)

    @property
    def C1(self) -> np.ndarray:
        """Selector f1 = C1 F1 (eq. (15)), n x (p1 n); empty when there is no actuator fault model."""
        return fault_model(self.n_dof, self.p1, self.h)[1] if self.actuator_faults else np.zeros((self.n_dof, 0))


def default_sensor_fault_rows(C0: np.ndarray, n_dof: int) -> tuple:
    """Rows of C = C0 (x) I_n that get a sensor fault channel when none are named.

    Every row whose C0 row does not read the integral state. A bias on a row that
    measures int e alone is indistinguishable from an offset of int e itself
    (PBH at eigenvalue 0), so putting a fault on every row of C0 = I_3 is
    provably unobservable.
    """
    C0 = np.atleast_2d(C0)
    return tuple(a * n_dof + i for a in range(C0.shape[0]) if C0[a, 0] == 0 for i in range(n_dof))


#: C0 rows (y = (C0 (x) I_n) [int e; e; e'], eq. (26)) that read one signal alone: the signals a sensor fault names.
SIGNAL_ROWS = {"integral": (1.0, 0.0, 0.0), "position": (0.0, 1.0, 0.0), "velocity": (0.0, 0.0, 1.0)}


def sensor_fault_channels(labels, dof_names, C0) -> tuple:
    """Measurement rows of named sensor faults, and which f2 channel estimates each of them.

    Parameters
    ----------
    labels : sequence of str
        The faults as ``<signal>.<dof>`` (a signal of SIGNAL_ROWS, a DOF of ``dof_names``), e.g.
        ``position.r_knee``, in any order.
    dof_names : sequence of str
        The agent's DOFs in state order.
    C0 : sequence of rows of 3 numbers
        What each DOF's sensors read of [int e, e, e'].

    Returns
    -------
    rows : tuple of int
        The faults' rows of C = C0 (x) I_n in ascending order, the order in which agent_error_system stacks
        the f2 channels (DesignSpec.sensor_fault_rows).
    channels : tuple of int
        ``channels[j]`` is the index of ``labels[j]``'s estimate in the f2 block (ObserverPid.sensor_fault).

    Raises
    ------
    ValueError
        A label that is not ``<signal>.<dof>``, a signal that no row of C0 reads alone, or two faults on
        one measurement row.
    """
    n = len(dof_names)
    C0 = [tuple(float(v) for v in row) for row in C0]
    listed = []
    for label in labels:
        signal, _, dof = label.partition(".")
        if signal not in SIGNAL_ROWS or dof not in dof_names:
            raise ValueError(f"{label!r} is not <{'|'.join(SIGNAL_ROWS)}>.<dof> with dof in {', '.join(dof_names)}")
        if SIGNAL_ROWS[signal] not in C0:
            raise ValueError(f"{label!r}: no row of C0 = {C0} reads {signal} alone, so the fault has no measurement")
        listed.append(C0.index(SIGNAL_ROWS[signal]) * n + list(dof_names).index(dof))
    if len(set(listed)) != len(listed):
        raise ValueError(f"{list(labels)}: two faults on the same measured signal; sum their profiles instead")
    rows = tuple(sorted(listed))
    return rows, tuple(rows.index(row) for row in listed)


def agent_error_system(
    n_dof: int,
    C0: np.ndarray = np.eye(3),
    p1: int = 3,
    p2: int = 3,
    h: float = 0.01,
    actuator_faults: bool = True,
    sensor_fault_rows=None,
) -> AugmentedSystem:
    """Build eq. (16) for the linearized agent (27) and check Assumption 4.1.

    ``C0`` (l0 x 3) says what each DOF's sensors read of [int e, e, de]; C = C0 (x) I_n
    has row a*n + i for C0 row a of DOF i. ``sensor_fault_rows`` lists the rows of C
    that carry a sensor fault f2 (None: see default_sensor_fault_rows; () for none).
    ``actuator_faults`` adds f1 on every input (n1 = m = n). The disturbance v
    stacks the faults' p-th derivatives [f1^(p1); f2^(p2)], entering through the
    residual directions of (13); a system without the actuator fault model
    instead takes the matched disturbance d3 of eq. (25) directly on B, as the
    first n channels of v (used by the baseline controller).

    Raises UnobservableError naming the unobservable mode, the measurement rows
    and the fault channels it involves.
    """
    if int(n_dof) != n_dof or n_dof < 1:
        raise ValueError(f"n_dof must be a positive integer, got {n_dof!r}")
    n = int(n_dof)
    C0 = np.atleast_2d(np.asarray(C0, dtype=float))
    if C0.shape[1] != 3:
        raise ValueError(f"C0 must have 3 columns ([int e, e, de]), got shape {C0.shape}")
    l0 = C0.shape[0]
    identity = np.eye(n)
    A = np.kron(A0, identity)
    B = np.kron(B0, identity)
    C = np.kron(C0, identity)

    if sensor_fault_rows is None:
        sensor_fault_rows = default_sensor_fault_rows(C0, n)
    sensor_fault_rows = tuple(sorted(int(r) for r in sensor_fault_rows))
    if len(set(sensor_fault_rows)) != len(sensor_fault_rows) or any(not 0 <= r < l0 * n for r in sensor_fault_rows):
        raise ValueError(f"sensor_fault_rows must be distinct rows of C (0..{l0 * n - 1}), got {sensor_fault_rows}")
    n_f2 = len(sensor_fault_rows)

    blocks_A, blocks_C = [A], [C]
    coupling_rows = [np.zeros((3 * n, 0))]
    disturbance_blocks = []
    if actuator_faults:
        A1, C1 = fault_model(n, p1, h)
        blocks_A.append(A1)
        blocks_C.append(np.zeros((l0 * n, A1.shape[0])))
        coupling_rows.append(B @ C1)
        disturbance_blocks.append(fault_disturbance(n, p1, h))
    if n_f2:
        A2, C2 = fault_model(n_f2, p2, h)
        placement = np.zeros((l0 * n, n_f2))
        placement[list(sensor_fault_rows), range(n_f2)] = 1.0
        blocks_A.append(A2)
        blocks_C.append(placement @ C2)
        coupling_rows.append(np.zeros((3 * n, A2.shape[0])))
        disturbance_blocks.append(fault_disturbance(n_f2, p2, h))

    A_bar = block_diag(*blocks_A)
    A_bar[: 3 * n, 3 * n :] = np.hstack(coupling_rows)  # B C1 of eq. (16)
    B_bar = np.vstack([B, np.zeros((A_bar.shape[0] - 3 * n, n))])
    C_bar = np.hstack(blocks_C)
    n_fault_channels = sum(block.shape[1] for block in disturbance_blocks)
    fault_residuals = (
        np.vstack([np.zeros((3 * n, n_fault_channels)), block_diag(*disturbance_blocks)])
        if disturbance_blocks
        else np.zeros((A_bar.shape[0], 0))
    )
    if actuator_faults:
        E = fault_residuals
    else:
        E = np.hstack([np.vstack([B, np.zeros((A_bar.shape[0] - 3 * n, n))]), fault_residuals])

    n_f1 = p1 * n if actuator_faults else 0
    plant = slice(0, 3 * n)
    f1 = slice(3 * n, 3 * n + n_f1)
    f2 = slice(3 * n + n_f1, A_bar.shape[0])
    measurement_labels = tuple(_measurement_label(C0[a], i) for a in range(l0) for i in range(n))
    state_labels = (
        tuple(f"{name}[{i}]" for name in PLANT_STATE_NAMES for i in range(n))
        + tuple(f"f1[{i}](t-{k}h)" for k in range(p1 if actuator_faults else 0) for i in range(n))
        + tuple(f"f2[y{r}](t-{k}h)" for k in range(p2 if n_f2 else 0) for r in sensor_fault_rows)
    )
    aug = AugmentedSystem(
        A=A_bar,
        B=B_bar,
        C=C_bar,
        E=E,
        n_dof=n,
        C0=C0,
        p1=p1,
        p2=p2,
        h=h,
        actuator_faults=bool(actuator_faults),
        sensor_fault_rows=sensor_fault_rows,
        plant=plant,
        f1=f1,
        f2=f2,
        state_labels=state_labels,
        measurement_labels=measurement_labels,
    )
    check_observability(aug)
    return aug


def _measurement_label(c0_row: np.ndarray, dof: int) -> str:
    terms = [
        f"{w:g}*{name}[{dof}]" if w != 1 else f"{name}[{dof}]" for w, name in zip(c0_row, PLANT_STATE_NAMES) if w != 0
    ]
    return " + ".join(terms) if terms else "0"


def unobservable_modes(A: np.ndarray, C: np.ndarray, eigenvalue: complex = 0.0, rtol: float = 1e-9) -> np.ndarray:
    """Basis (columns) of the PBH kernel {w : (lambda I - A) w = 0, C w = 0} at one eigenvalue.

    The basis is brought to reduced row-echelon form (each vector has a pivot
    state where the others vanish), so structured kernels come out one mode per
    DOF rather than mixed by the SVD.
    """
    pencil = np.vstack([eigenvalue * np.eye(A.shape[0]) - A, C])
    _, singular_values, vh = np.linalg.svd(pencil)
    rank = int(np.sum(singular_values > rtol * singular_values[0]))
    kernel = vh[rank:].conj().T
    if kernel.shape[1] == 0:
        return kernel
    return _rref_rows(kernel.T).T


def _rref_rows(rows: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    rows = rows.copy()
    pivot_row = 0
    for col in range(rows.shape[1]):
        if pivot_row == rows.shape[0]:
            break
        best = pivot_row + int(np.argmax(np.abs(rows[pivot_row:, col])))
        if abs(rows[best, col]) < tol:
            continue
        rows[[pivot_row, best]] = rows[[best, pivot_row]]
        rows[pivot_row] /= rows[pivot_row, col]
        for r in range(rows.shape[0]):
            if r != pivot_row:
                rows[r] -= rows[r, col] * rows[pivot_row]
        pivot_row += 1
    rows[np.abs(rows) < tol] = 0.0
    return rows / np.linalg.norm(rows, axis=1, keepdims=True)


def check_observability(aug: AugmentedSystem) -> None:
    """PBH test of Assumption 4.1 at the only eigenvalue (0) of A_bar; raise UnobservableError if it fails."""
    kernel = unobservable_modes(aug.A, aug.C, 0.0)
    if kernel.shape[1] == 0:
        return
    labels = aug.state_labels
    described = []
    for mode in kernel.T[:4]:
        support = np.flatnonzero(np.abs(mode) > 1e-8)
        combination = " + ".join(f"{mode[s]:+.3g}*{labels[s]}" for s in support)
        rows = sorted({r for r in range(aug.n_outputs) if np.any(aug.C[r, support] != 0)})
        faults = sorted({labels[s].split("(")[0] for s in support if labels[s].startswith("f")})
        measured = ", ".join(f"y{r} = {aug.measurement_labels[r]}" for r in rows) or "no measurement"
        described.append(
            f"  mode [{combination}] (eigenvalue 0): involves measurement rows {measured}; "
            f"fault channels {', '.join(faults) or 'none'}"
        )
    more = f"\n  ... and {kernel.shape[1] - 4} more" if kernel.shape[1] > 4 else ""
    hint = ""
    if any(
        np.atleast_2d(aug.C0)[a, 0] != 0 and a * aug.n_dof + i in aug.sensor_fault_rows
        for a in range(aug.C0.shape[0])
        for i in range(aug.n_dof)
    ):
        hint = (
            "\n  A constant bias on a measurement of int e is indistinguishable from an offset of int e: "
            "drop the sensor fault channel on that row (the default keeps faults off integral rows)."
        )
    if np.all(np.atleast_2d(aug.C0)[:, 0] == 0):
        hint += "\n  No measurement reads int e: its offset is invisible; add a C0 row with a nonzero first column."
    raise UnobservableError(
        f"Assumption 4.1 fails: (A_bar, C_bar) of eq. (16) loses PBH rank by {kernel.shape[1]} at eigenvalue 0 "
        f"(C0 = {np.atleast_2d(aug.C0).tolist()}, sensor_fault_rows = {aug.sensor_fault_rows}, "
        f"actuator_faults = {aug.actuator_faults}).\n" + "\n".join(described) + more + hint
    )
