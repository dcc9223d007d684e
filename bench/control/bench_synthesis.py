"""Synthesis time, full vs decomposed (eq. (29), Remark 5), with the achieved rho of each.

    ./urts exec .venv/bin/python bench/control/bench_synthesis.py [--full-timeout 300] [--agents uav biped]

For each agent the design of its standalone spec (src/urts_control/specs/*.yaml,
mode ftc, same weights) is synthesised twice, without the cache:

* full: one controller LMI and one observer LMI on the whole augmented system (16);
* decomposed: n per-DOF problems, reassembled and verified on the whole system.

Both are verified the same way (closed-loop eigenvalues, Riccati-like residual,
independent H-infinity norm), and the verified norm is printed with rho. The
full solve runs in a child process with a wall-clock cap: when it does not
finish, the cap is printed as a lower bound on its time (and the speed-up as a
lower bound). ``--scaling`` adds full vs decomposed on the biped's structure for
n = 1..4 DOFs, where both finish, to compare rho and fit the growth of the full
solve. Figures are single-threaded wall times on a shared machine: quote the
load average printed with them.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import queue as queue_module
import time
from pathlib import Path

import numpy as np

from urts_control.core.augmented_system import agent_error_system
from urts_control.core.decomposition import synthesize_decomposed
from urts_control.core.synthesis import synthesize
from urts_control.simulate import load_spec

SPECS = Path(__file__).resolve().parents[2] / "src" / "urts_control" / "specs"
AGENT_SPECS = {"uav": "uav_helix.yaml", "biped": "biped_joints.yaml"}


def _problem(design):
    """(aug, per-DOF weights, full weights) of a DesignSpec, as design.design_gains builds them."""
    aug = design.error_system()
    n = design.n_dof
    q1 = np.asarray(design.q1 or np.ones(3 * n), dtype=float)
    r = np.asarray(design.r or np.ones(n), dtype=float)
    common = dict(
        measurement_noise=design.measurement_noise, solver=design.solver, observer_decay_rate=design.observer_decay_rate
    )
    per_dof = dict(
        Q1_per_dof=[np.diag(q1[[i, n + i, 2 * n + i]]) for i in range(n)],
        Q2_per_dof=[design.q2] * n,
        R_per_dof=[np.array([[r[i]]]) for i in range(n)],
        **common,
    )
    full = dict(Q1=np.diag(q1), Q2=design.q2 * np.eye(aug.n_states), R=np.diag(r), **common)
    return aug, per_dof, full


def _summary(result, seconds):
    return {
        "seconds": seconds,
        "solve_s": result.solve_time_s,
        "rho": result.rho,
        "hinf_norm": result.hinf_norm,
        "lmi_residual": result.lmi_residual,
        "status": result.status,
        "solver": result.solver,
    }


def _full_child(aug, weights, queue):
    start = time.perf_counter()
    result = synthesize(aug, **weights)
    queue.put(_summary(result, time.perf_counter() - start))


def run_full(aug, weights, cap_s):
    """Full synthesis in a child process; None when it exceeds cap_s (then it is terminated).

    The child is spawned, not forked: a child forked after the decomposed solves inherits a held lock of the
    solver stack and waits on it forever at 0 % CPU (seen on 2026-12-15; the "> 400 s (stopped)"
    figures of the day before may have been such a child).
    """
    context = multiprocessing.get_context("spawn")
    queue = context.Queue()
    child = context.Process(target=_full_child, args=(aug, weights, queue))
    child.start()
    started = time.perf_counter()
    child.join(cap_s)
    if child.is_alive():
        child.terminate()
        child.join()
        return None
    try:
        return queue.get(timeout=10.0)
    except queue_module.Empty:
        raise RuntimeError(
            f"the full synthesis child exited ({child.exitcode}) after "
            f"{time.perf_counter() - started:.0f} s without a result"
        ) from None


def run_decomposed(aug, weights, reuse_identical=True):
    start = time.perf_counter()
    result = synthesize_decomposed(aug, reuse_identical=reuse_identical, **weights)
    summary = _summary(result, time.perf_counter() - start)
    summary["subproblems_solved"] = result.details["subproblems_solved"]
    return summary


def bench_agent(agent: str, cap_s: float) -> dict:
    design = load_spec(SPECS / AGENT_SPECS[agent], "ftc").design
    aug, per_dof, full_weights = _problem(design)
    decomposed = run_decomposed(aug, per_dof)
    every_dof = run_decomposed(aug, per_dof, reuse_identical=False)
    full = run_full(aug, full_weights, cap_s)
    return {
        "agent": agent,
        "n_dof": aug.n_dof,
        "states": aug.n_states,
        "decomposed": decomposed,
        "decomposed_every_dof_solved": every_dof,
        "full": full,
        "full_cap_s": cap_s,
    }


def bench_scaling(cap_s: float, sizes=(1, 2, 3, 4)) -> list:
    """Biped-like structure (C0 = I3, actuator faults, no sensor faults, unit weights) at growing n."""
    rows = []
    for n in sizes:
        aug = agent_error_system(n, np.eye(3), sensor_fault_rows=())
        weights = dict(Q1_per_dof=[np.diag([10.0, 100.0, 1.0])] * n, R_per_dof=[np.array([[0.1]])] * n)
        decomposed = run_decomposed(aug, weights, reuse_identical=False)
        full = run_full(aug, dict(Q1=np.kron(np.diag([10.0, 100.0, 1.0]), np.eye(n)), R=0.1 * np.eye(n)), cap_s)
        rows.append({"n_dof": n, "states": aug.n_states, "decomposed": decomposed, "full": full})
        print(_line(f"n={n}", aug.n_states, full, decomposed, cap_s), flush=True)
    return rows


def _line(label, states, full, decomposed, cap_s):
    if full is None:
        full_text, ratio = f"full > {cap_s:.0f} s (not finished, stopped)", f">= {cap_s / decomposed['seconds']:.0f}x"
    else:
        full_text = f"full {full['seconds']:.2f} s rho {full['rho']:.6g} (norm {full['hinf_norm']:.6g})"
        ratio = f"{full['seconds'] / decomposed['seconds']:.1f}x"
    return (
        f"{label:8s} N={states:3d}  {full_text}  |  decomposed {decomposed['seconds']:.3f} s rho "
        f"{decomposed['rho']:.6g} (norm {decomposed['hinf_norm']:.6g}, {decomposed['subproblems_solved']} solves)"
        f"  speed-up {ratio}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--full-timeout", type=float, default=300.0, help="cap (s) on each full synthesis")
    parser.add_argument("--agents", nargs="*", default=["uav", "biped"], choices=sorted(AGENT_SPECS))
    parser.add_argument("--scaling", action="store_true", help="also n = 1..4 full vs decomposed")
    parser.add_argument("--json", help="write the figures to this file")
    args = parser.parse_args()
    print(f"nproc {os.cpu_count()}, load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}", flush=True)
    report = {"agents": [], "scaling": []}
    for agent in args.agents:
        row = bench_agent(agent, args.full_timeout)
        report["agents"].append(row)
        print(_line(agent, row["states"], row["full"], row["decomposed"], args.full_timeout), flush=True)
        every = row["decomposed_every_dof_solved"]
        print(
            f"{'':8s} decomposed solving every DOF ({every['subproblems_solved']} solves): {every['seconds']:.3f} s "
            f"rho {every['rho']:.6g}",
            flush=True,
        )
    if args.scaling:
        report["scaling"] = bench_scaling(args.full_timeout)
    print(f"load average after {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2, default=float))


if __name__ == "__main__":
    main()
