"""The standalone specs with each int x measurement: the table of docs/RESULTS.md, section 1 (issue 14, item 1).

    URTS_CACHE_DIR=$(mktemp -d) ./urts exec python bench/control/integral_table.py [--json OUT.json]

Runs src/urts_control/specs/*.yaml as shipped, with the FTC and the baseline, once per
``integral_measurement`` (velocity: the node's; sensor: the paper's eq. (9); position: the measured error
integrated), plus the UAV spec with a velocity-sensor bias, and prints the Markdown table with the machine and
commit it ran on. The attenuation figures are the design's: for the sensor loop (core/sampled_data.py) and for the
loop with the velocity integral (core/velocity_integral.py).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import time
from pathlib import Path

import yaml

from urts_control.simulate import metrics, parse_spec, simulate

ROOT = Path(__file__).resolve().parents[2]
SPECS = ROOT / "src" / "urts_control" / "specs"
VELOCITY_BIAS = {"signal": "velocity", "dof": "x", "profile": {"kind": "bias", "value": 0.05, "start": 2.0}}
CASES = [
    (spec, mode, integral, False)
    for spec in ("uav_helix", "biped_joints")
    for mode in ("ftc", "baseline")
    for integral in ("velocity", "sensor", "position")
]
CASES += [("uav_helix", "ftc", integral, True) for integral in ("velocity", "sensor")]


def run(spec_name: str, mode: str, integral: str, velocity_bias: bool) -> dict:
    raw = yaml.safe_load((SPECS / f"{spec_name}.yaml").read_text())
    raw["controller"]["mode"], raw["integral_measurement"] = mode, integral
    if velocity_bias:
        raw["sensor_faults"] = raw["sensor_faults"] + [VELOCITY_BIAS]
    spec = parse_spec(raw, f"{spec_name}.yaml")
    started = time.perf_counter()
    result = metrics(spec, simulate(spec))
    result.update(spec_name=spec_name, velocity_bias=velocity_bias, wall_s=time.perf_counter() - started)
    return result


def _g(value) -> str:
    return f"{value:.4g}"


def _errors(result: dict) -> str:
    actuator = ", ".join(f"{k} {_g(v)}" for k, v in result["actuator_fault_estimation_rms_steady"].items())
    sensor = ", ".join(f"{k} {_g(v)}" for k, v in result["sensor_fault_estimation_rms_steady"].items())
    return f"d1: {actuator}; f2: {sensor}" if actuator or sensor else "-"


def _channels(norms: dict) -> str:
    return " / ".join(_g(norms[key]) for key in ("total", "from_disturbance", "from_noise"))


def _attenuation(result: dict) -> list:
    """The attenuation cells of the loop this run's int x makes: continuous, sampled, and for the velocity integral
    the sampled loop without its modes on the unit circle and the frequency below which those modes dominate."""
    att = result["attenuation"]
    integral = result["integral_measurement"]
    if result["velocity_bias"]:  # its design has a velocity-fault channel, which reaches the integral from velocity
        return ["-"] * 4
    if integral == "sensor":
        return [_channels(att["continuous"]), _channels(att["sampled"]), "-", "-"]
    if integral == "position":
        return ["not modelled"] * 4
    loop = att["velocity_integral_loop"]
    # continuous time integrates the velocity exactly: v sees the sensor loop, the noise an integrator at s = 0
    return [
        f"inf / {_g(att['continuous']['from_disturbance'])} / inf (by argument)",
        f"inf / inf / inf ({loop['modes_on_unit_circle']} modes at z = 1)",
        _channels(loop["sampled_without_unit_circle_modes"]),
        _channels(loop["unit_circle_modes_dominate_below_rad_s"]),
    ]


def table(results: list) -> str:
    lines = [
        "| spec | controller | int x | steady RMS | settling (s) | fault-estimate error RMS, steady | rho | "
        "continuous: total / from v / from eta | sampled at 10 ms: total / from v / from eta | "
        "sampled without the z = 1 modes | below which those modes dominate (rad/s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        spec = r["spec_name"] + (" + 0.05 m/s x-velocity bias from 2 s" if r["velocity_bias"] else "")
        cells = [
            spec,
            r["mode"],
            r["integral_measurement"],
            _g(r["tracking_rms_steady"]),
            _g(r["settling_time_s"]),
            _errors(r),
            _g(r["rho"]),
            *_attenuation(r),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--json", help="also write every run's metrics here")
    args = parser.parse_args()
    commit = subprocess.run(
        ["git", "describe", "--always", "--dirty"], cwd=ROOT, capture_output=True, text=True
    ).stdout.strip()
    print(
        f"{platform.node()}: {os.cpu_count()} cores, load average "
        f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}; commit {commit}"
    )
    results = [run(*case) for case in CASES]
    print(table(results))
    print(
        f"load average at the end {' '.join(f'{v:.1f}' for v in os.getloadavg())}; "
        f"wall {sum(r['wall_s'] for r in results):.0f} s"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
