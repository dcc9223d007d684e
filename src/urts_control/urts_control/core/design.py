"""The controller's gains: the design spec, its H-infinity synthesis (core/synthesis.py) and the on-disk cache.

A :class:`DesignSpec` fixes everything that determines K and L (eqs. (18), (28)); :func:`design_gains` solves the
synthesis of Appendix A1 for it once and caches the result by the spec's hash ($URTS_CACHE_DIR/gains, default
~/.cache/urts/gains), so a node restart is instant. :func:`check_sampled_loop` refuses gains that the control period
cannot carry.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .augmented_system import AugmentedSystem, agent_error_system
from .observer import sampled_loop_spectral_radius

MODES = ("ftc", "baseline")
SYNTHESIS_METHODS = ("full", "decomposed")
#: Bumped whenever the meaning of a cached design changes.
DESIGN_CACHE_VERSION = 1


@dataclass(frozen=True)
class DesignSpec:
    """Everything that determines K and L; its hash keys the on-disk cache.

    ``q1`` is the diagonal of Q1 on e = [int e (n); e (n); e' (n)] (3n
    values), ``q2`` scales Q2 = q2 I on the estimation error, ``r`` the
    diagonal of R (n values). ``rho`` None means minimise. ``measurement_noise``
    is the scale sigma of the noise channel y = C_bar x_bar + sigma eta that
    bounds the observer gain (lmi.noise_matrix); smaller gives faster
    fault estimates and larger L. ``observer_decay_rate`` > 0 bounds every
    observer pole's real part by its negative. Sensor faults are
    named by measurement rows of C = C0 (x) I_n (row a*n + i: C0 row a, DOF i).
    """

    n_dof: int
    mode: str = "ftc"
    C0: tuple = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    p1: int = 3
    p2: int = 3
    h: float = 0.01
    sensor_fault_rows: tuple = ()
    q1: tuple = ()
    q2: float = 1.0
    r: tuple = ()
    rho: float | None = None
    method: str = "full"
    solver: str = "CLARABEL"
    measurement_noise: float = 1e-2
    observer_decay_rate: float = 0.0

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.method not in SYNTHESIS_METHODS:
            raise ValueError(f"synthesis method must be one of {SYNTHESIS_METHODS}, got {self.method!r}")
        if self.q1 and len(self.q1) != 3 * self.n_dof:
            raise ValueError(f"q1 needs 3 n = {3 * self.n_dof} diagonal entries, got {len(self.q1)}")
        if self.observer_decay_rate < 0:
            raise ValueError(f"observer_decay_rate must be >= 0, got {self.observer_decay_rate}")
        if self.r and len(self.r) != self.n_dof:
            raise ValueError(f"r needs n = {self.n_dof} diagonal entries, got {len(self.r)}")

    def key(self) -> str:
        text = json.dumps({"version": DESIGN_CACHE_VERSION, **asdict(self)}, sort_keys=True, default=float)
        return hashlib.sha256(text.encode()).hexdigest()[:20]

    def weights(self, n_states: int) -> tuple:
        """(Q1, Q2, R) of the synthesis: diag(q1), q2 I (n_states), diag(r); identities where q1, r are empty."""
        n = self.n_dof
        q1 = np.asarray(self.q1 or np.ones(3 * n), dtype=float)
        r = np.asarray(self.r or np.ones(n), dtype=float)
        return np.diag(q1), self.q2 * np.eye(n_states), np.diag(r)

    def error_system(self) -> AugmentedSystem:
        """Eq. (16) for this spec (raises UnobservableError naming the mode)."""
        ftc = self.mode == "ftc"
        return agent_error_system(
            self.n_dof,
            np.array(self.C0, dtype=float),
            p1=self.p1,
            p2=self.p2,
            h=self.h,
            actuator_faults=ftc,
            sensor_fault_rows=self.sensor_fault_rows if ftc else (),
        )


@dataclass(frozen=True)
class GainDesign:
    aug: AugmentedSystem
    K: np.ndarray
    L: np.ndarray
    rho: float
    hinf_norm: float
    synthesis_time_s: float
    method: str
    solver: str
    from_cache: bool = False


def default_cache_dir() -> Path:
    """$URTS_CACHE_DIR/gains, else ~/.cache/urts/gains."""
    root = os.environ.get("URTS_CACHE_DIR")
    return (Path(root) if root else Path.home() / ".cache" / "urts") / "gains"


def cached_design_path(spec: DesignSpec, cache_dir: Path | str | None = None) -> Path:
    return Path(cache_dir or default_cache_dir()) / f"design_{spec.key()}.npz"


def load_cached_design(spec: DesignSpec, cache_dir: Path | str | None = None) -> GainDesign | None:
    """The cached design of ``spec``, or None when there is none (or it does not fit the spec's system)."""
    path = cached_design_path(spec, cache_dir)
    if not path.exists():
        return None
    aug = spec.error_system()
    with np.load(path) as stored:
        if stored["K"].shape != (aug.n_inputs, aug.n_states) or stored["L"].shape != (aug.n_states, aug.n_outputs):
            return None
        return GainDesign(
            aug,
            stored["K"],
            stored["L"],
            float(stored["rho"]),
            float(stored["hinf_norm"]),
            float(stored["synthesis_time_s"]),
            str(stored["method"]),
            str(stored["solver"]),
            True,
        )


def store_design(spec: DesignSpec, design: GainDesign, cache_dir: Path | str | None = None) -> Path:
    path = cached_design_path(spec, cache_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
    np.savez(
        tmp,
        K=design.K,
        L=design.L,
        rho=design.rho,
        hinf_norm=design.hinf_norm,
        synthesis_time_s=design.synthesis_time_s,
        method=design.method,
        solver=design.solver,
    )
    os.replace(tmp, path)  # atomic: a concurrent reader sees all of it or nothing
    return path


def design_gains(spec: DesignSpec, cache_dir: Path | str | None = None, use_cache: bool = True) -> GainDesign:
    """K, L for ``spec`` by the H-infinity synthesis, from the cache when this spec was solved before.

    Raises UnobservableError (Assumption 4.1) or InfeasibleSynthesisError
    (ValueErrors with the cause in the message).
    """
    if use_cache:
        cached = load_cached_design(spec, cache_dir)
        if cached is not None:
            return cached
    aug = spec.error_system()
    # cvxpy is imported only when a solve is needed
    from .decomposition import synthesize_decomposed
    from .synthesis import SynthesisOptions, synthesize

    n = spec.n_dof
    Q1, Q2, R = spec.weights(aug.n_states)
    rho = spec.rho
    options = SynthesisOptions(
        solver=spec.solver, measurement_noise=spec.measurement_noise, observer_decay_rate=spec.observer_decay_rate
    )
    start = time.perf_counter()
    if spec.method == "decomposed":
        result = synthesize_decomposed(
            aug,
            Q1_per_dof=[Q1[np.ix_(own, own)] for own in (np.arange(3) * n + i for i in range(n))],
            Q2_per_dof=[spec.q2] * n,
            R_per_dof=[R[i : i + 1, i : i + 1] for i in range(n)],
            rho_per_dof=None if rho is None else [rho] * n,
            options=options,
        )
    else:
        result = synthesize(aug, Q1=Q1, Q2=Q2, R=R, rho=rho, options=options)
    design = GainDesign(
        aug,
        result.K,
        result.L,
        float(result.rho),
        float(result.hinf_norm),
        time.perf_counter() - start,
        spec.method,
        str(result.solver),
    )
    if use_cache:
        store_design(spec, design, cache_dir)
    return design


def check_sampled_loop(design: GainDesign, period: float, max_radius: float = 0.9999) -> float:
    """Spectral radius of the sampled loop at ``period``; ValueError if it is not stable."""
    aug = design.aug
    exogenous = slice(aug.f1.start, aug.n_states)
    radius = sampled_loop_spectral_radius(aug.A, aug.B, aug.C, design.K, design.L, period, exogenous)
    if radius >= max_radius:
        raise ValueError(
            f"control period {period:g} s is too long for these gains: the sampled observer-controller loop has "
            f"spectral radius {radius:.4f} >= 1; shorten the period or lower the weights"
        )
    return radius
