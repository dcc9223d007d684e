"""Every standalone figure of docs/RESULTS.md (issue 14, item 6), from one command:

    ./urts exec python bench/results/make_all.py [--out docs/img/results]

Runs the control simulator on the shipped specs (uav_helix, biped_joints) and the paper-setting specs (uav_paper,
biped_paper), each with the FTC and the no-FTC baseline on the same faults, with the deployed int x
(``integral_measurement: velocity``, as shipped). Writes per run the simulator's own plots (tracking, faults against
their estimates, inputs) as ``<spec>_<mode>_<plot>.png``, per spec ``<spec>_error.png`` (the tracked error norm of both
controllers), and ``table.md`` / ``table.json`` with the figures; prints the table, the CPU model (/proc/cpuinfo) and
the git commit that made them. Gains are synthesised or read from the cache ($URTS_CACHE_DIR) as the simulator does.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import time
from pathlib import Path

import numpy as np

from urts_control.simulate import load_spec, metrics, simulate, write_plots

ROOT = Path(__file__).resolve().parents[2]
SPECS = ("uav_helix", "biped_joints", "uav_paper", "biped_paper")
MODES = ("ftc", "baseline")


def machine() -> str:
    """CPU model and count from /proc/cpuinfo (the platform's processor string where there is none)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
        models = [line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")]
        return f"{models[0]} x {len(models)}" if models else platform.processor()
    except OSError:
        return platform.processor() or platform.machine()


def commit() -> str:
    def git(*args):
        return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True).stdout.strip()

    dirty = git("status", "--porcelain", "--untracked-files=no")
    return git("rev-parse", "--short", "HEAD") + (" (with uncommitted changes)" if dirty else "")


def error_norm(spec, history) -> np.ndarray:
    error = history["x"] - history["r"]
    if spec.agent == "uav":
        error[:, 5] = (error[:, 5] + np.pi) % (2 * np.pi) - np.pi
        error = error[:, :3]
    return np.linalg.norm(error, axis=1)


def plot_errors(name: str, runs: dict, out: Path) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3))
    for mode, (spec, history, _) in runs.items():
        ax.semilogy(history["t"], np.maximum(error_norm(spec, history), 1e-5), lw=1, label=mode)
    unit = "m" if next(iter(runs.values()))[0].agent == "uav" else "rad"
    ax.set(xlabel="t (s)", ylabel=f"|e| ({unit})", title=f"{name}: tracked error norm, FTC against the baseline")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / f"{name}_error.png"
    fig.savefig(path, dpi=72)
    plt.close(fig)
    return str(path)


def row(name: str, ftc: dict, baseline: dict) -> dict:
    att = ftc["attenuation"]
    return {
        "spec": name,
        "settling_ftc_s": ftc["settling_time_s"],
        "settling_baseline_s": baseline["settling_time_s"],
        "steady_rms_ftc": ftc["tracking_rms_steady"],
        "steady_rms_baseline": baseline["tracking_rms_steady"],
        "ratio": baseline["tracking_rms_steady"] / ftc["tracking_rms_steady"],
        "sensor_fault_error_rms": ftc["sensor_fault_estimation_rms_steady"],
        "sensor_fault_rms": ftc["sensor_fault_rms"],
        "actuator_fault_error_rms": ftc["actuator_fault_estimation_rms_steady"],
        "lumped_actuator_fault_rms": ftc["lumped_actuator_fault_rms"],
        "rho_ftc": ftc["rho"],
        "sampled_norm_ftc": att["sampled"]["total"],
        "saturated_ftc": ftc["saturated_fraction"],
        "saturated_baseline": baseline["saturated_fraction"],
    }


def _g(x) -> str:
    return f"{x:.3g}"


def markdown(rows: list) -> str:
    lines = [
        "| spec | settling FTC / baseline (s) | steady RMS FTC / baseline | ratio | sensor-fault estimate error RMS "
        "(fault RMS) | worst actuator-fault estimate error RMS (lumped fault RMS) | rho FTC | sampled norm FTC |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        sensor = ", ".join(
            f"{k} {_g(v)} ({_g(r['sensor_fault_rms'][k])})" for k, v in r["sensor_fault_error_rms"].items()
        )
        worst = max(r["actuator_fault_error_rms"], key=r["actuator_fault_error_rms"].get)
        actuator = f"{worst} {_g(r['actuator_fault_error_rms'][worst])} ({_g(r['lumped_actuator_fault_rms'][worst])})"
        lines.append(
            f"| {r['spec']} | {_g(r['settling_ftc_s'])} / {_g(r['settling_baseline_s'])} | "
            f"{_g(r['steady_rms_ftc'])} / {_g(r['steady_rms_baseline'])} | {r['ratio']:.1f}x | {sensor} | {actuator} | "
            f"{_g(r['rho_ftc'])} | {_g(r['sampled_norm_ftc'])} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=str(ROOT / "docs" / "img" / "results"))
    parser.add_argument("--specs", nargs="*", default=list(SPECS), choices=SPECS)
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    rows = []
    for name in args.specs:
        runs = {}
        for mode in MODES:
            spec = load_spec(ROOT / "src" / "urts_control" / "specs" / f"{name}.yaml", mode)
            history = simulate(spec)
            result = metrics(spec, history)
            run_dir = out / f".{name}_{mode}"
            run_dir.mkdir(exist_ok=True)
            for plot in write_plots(spec, history, run_dir):
                Path(plot).replace(out / f"{name}_{mode}_{Path(plot).name}")
            run_dir.rmdir()
            runs[mode] = (spec, history, result)
            rms, settling = result["tracking_rms_steady"], result["settling_time_s"]
            print(f"{name} {mode}: steady RMS {rms:.4g}, settling {settling:.3g} s")
        plot_errors(name, runs, out)
        rows.append(row(name, runs["ftc"][2], runs["baseline"][2]))
    took = time.perf_counter() - started
    footer = f"Machine: {machine()}, Python {platform.python_version()}; commit {commit()}; {took:.0f} s."
    table = markdown(rows)
    (out / "table.md").write_text(table + "\n\n" + footer + "\n")
    (out / "table.json").write_text(json.dumps({"rows": rows, "machine": machine(), "commit": commit()}, indent=2))
    print(table)
    print(footer)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
