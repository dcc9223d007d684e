"""The attack scenario under the H-infinity FTC and under the baseline controller, side by side (issue 13, item 5).

    ./urts exec python bench/mission/attack.py [--modes ftc baseline] [--domain-id 175] [--out out/attack]

Each run is ``./urts run`` (recording on: the summary's fault and ground-truth scores come from run.mcap) of
src/urts_bringup/scenarios/attack.yaml with ``control.mode`` set to each mode in turn. Printed per mode: the
mission's end, falls, the estimate of each fault against its injected truth (RMS error / RMS truth; the baseline
has no fault states, so nothing), and the UAV's ground-truth position error (max and RMS after its first second)
next to the error its controller believes (controller_status). With ``--figures DIR``: the UAV's ground-truth
error of every mode over time, the attack's window shaded (``attack_uav_true_error.png``), and each mode's fault
estimates against the truth as the run's report draws them (``attack_faults_<mode>.png``). Not a CI test
(tests/test_attack.py runs the FTC half); figures in docs/BENCHMARKS.md and docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "src" / "urts_bringup" / "scenarios" / "attack.yaml"


def scenario_for(mode: str, folder: Path) -> Path:
    doc = yaml.safe_load(SCENARIO.read_text())
    doc["control"]["mode"] = mode
    path = folder / f"attack_{mode}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def run(mode: str, domain_id: int, out: Path, folder: Path) -> dict:
    run_dir = out / mode
    cmd = [str(ROOT / "urts"), "run", str(scenario_for(mode, folder)), "--domain-id", str(domain_id)]
    cmd += ["--out", str(run_dir)]
    print(f"$ {' '.join(cmd)}", flush=True)
    code = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT).returncode
    summary = json.loads((run_dir / "summary.json").read_text())
    uav = summary["tracking_error"]["/team_1/uav"]
    print(
        f"  {mode}: exit {code}, {summary['end_reason']}, falls {summary['falls']}, "
        f"{summary['sim_time_s']} sim s in {summary['wall_time_s']} wall s",
        flush=True,
    )
    for entry in summary["fault_estimation"]:
        if "rms_error" in entry:
            ratio = entry["rms_error"] / entry["rms_truth"]
            print(
                f"    {entry['agent']} {entry['target']} {entry['channel']}: estimate RMS error "
                f"{entry['rms_error']:.4f} for RMS truth {entry['rms_truth']:.4f} ({ratio:.1%}), "
                f"max error {entry['max_error']:.4f}",
                flush=True,
            )
        else:
            print(f"    {entry['agent']} {entry['target']} {entry['channel']}: not estimated", flush=True)
    print(
        f"    UAV ground-truth position error: max {uav.get('true_position_max_after_2s')} m, RMS "
        f"{uav.get('true_position_rms_after_2s')} m; its controller's own |e|: max after 2 s {uav['max_after_2s']}",
        flush=True,
    )
    return {"mode": mode, "exit": code, "summary": summary}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", nargs="+", default=["ftc", "baseline"], choices=["ftc", "baseline"])
    parser.add_argument("--domain-id", type=int, default=175)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "attack")
    parser.add_argument("--json", type=Path, help="write the results here")
    parser.add_argument("--figures", type=Path, help="write the figures to this folder")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        results = [run(mode, args.domain_id + i, args.out, Path(folder)) for i, mode in enumerate(args.modes)]
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    if args.figures:
        write_figures(args.modes, args.out, args.figures)
    return 0


def write_figures(modes, out: Path, folder: Path) -> None:
    import base64

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from urts_bringup.ground_truth import true_uav_errors
    from urts_bringup.report import faults_figure, read_recording
    from urts_common.scenario import load_scenario

    folder.mkdir(parents=True, exist_ok=True)
    scenario = load_scenario(str(SCENARIO))
    attack = next(f for f in scenario.faults if f.agent.endswith("/uav"))
    fig, ax = plt.subplots(figsize=(10, 3.2))
    ax.axvspan(attack.profile["start"], attack.profile["stop"], color="tab:red", alpha=0.12, label="attack on x")
    for mode in modes:
        messages = read_recording(out / mode / "run.mcap", lambda topic: "/uav/" in topic or "fault" in topic)
        errors = true_uav_errors("/team_1/uav", messages, 2.0)
        ax.plot(errors[:, 0], errors[:, 1], label=mode, linewidth=0.9)
        png = faults_figure(scenario, messages)
        (folder / f"attack_faults_{mode}.png").write_bytes(base64.b64decode(png))
    ax.set_xlabel("sim s")
    ax.set_ylabel("m")
    ax.set_title("UAV: ground-truth distance to its reference (the attack moves its measured x by +0.5 m)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(folder / "attack_uav_true_error.png", dpi=110)
    print(f"figures in {folder}", flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
