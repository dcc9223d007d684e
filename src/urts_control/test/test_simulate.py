"""Standalone tracking simulator: a short UAV helix run, FTC vs baseline under the same faults, and the CLI."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from urts_control.simulate import SpecError, main, metrics, parse_spec, simulate

SPECS = Path(__file__).resolve().parents[1] / "specs"


def _uav_spec(duration, mode):
    raw = yaml.safe_load((SPECS / "uav_helix.yaml").read_text())
    raw["duration"] = duration
    raw["controller"]["mode"] = mode
    return parse_spec(raw, "uav_helix.yaml (shortened)")


@pytest.fixture(scope="module")
def short_runs(private_gain_cache):
    """4 s of the shipped UAV spec (helix, sinusoidal d1, smoothed-square altitude-sensor fault), both controllers."""
    runs = {}
    for mode in ("ftc", "baseline"):
        spec = _uav_spec(4.0, mode)
        runs[mode] = (spec, metrics(spec, simulate(spec)))
    return runs


def test_ftc_settles_within_two_seconds_and_estimates_the_faults(short_runs):
    spec, m = short_runs["ftc"]
    print(
        json.dumps(
            {
                k: m[k]
                for k in (
                    "tracking_rms_steady",
                    "settling_time_s",
                    "actuator_fault_estimation_rms_steady",
                    "sensor_fault_estimation_rms_steady",
                )
            },
            indent=1,
        )
    )
    assert m["settling_time_s"] <= 2.0
    assert m["verified_hinf_norm"] <= m["rho"] * (1 + 1e-4)
    # the estimates follow: error RMS well below the fault's own RMS
    for name, error in m["sensor_fault_estimation_rms_steady"].items():
        assert error < 0.25 * m["sensor_fault_rms"][name]
    # in 2-4 s the x estimate still rings (docs/BENCHMARKS.md); z carries the large disturbance and must follow
    actuator = m["actuator_fault_estimation_rms_steady"]
    assert actuator["z"] < 0.5 * m["lumped_actuator_fault_rms"]["z"]
    for name, error in actuator.items():
        assert error < 0.8 * m["lumped_actuator_fault_rms"][name]


def test_ftc_tracking_rms_is_several_times_smaller_than_the_baseline(short_runs):
    """Over 2-4 s the ratio is about 3.5 (the FTC's early ringing is inside the window); the issue's 5x is met on
    the full 12 s spec (8.3x with the spec's velocity integral, 8.9x with the int x sensor: docs/RESULTS.md), which
    is too long for a unit test."""
    ftc, baseline = short_runs["ftc"][1], short_runs["baseline"][1]
    ratio = baseline["tracking_rms_steady"] / ftc["tracking_rms_steady"]
    print(
        f"steady tracking RMS: ftc {ftc['tracking_rms_steady']:.4f} m, baseline "
        f"{baseline['tracking_rms_steady']:.4f} m, "
        f"ratio {ratio:.2f}"
    )
    assert ratio >= 3.0


@pytest.fixture(scope="module")
def biped_runs(private_gain_cache):
    """4 s of the shipped 12-joint fixed-base biped spec (joint sines, knee and hip torque sines, knee encoder
    fault, 3x joint damping in the plant), both controllers."""
    raw = yaml.safe_load((SPECS / "biped_joints.yaml").read_text())
    raw["duration"] = 4.0
    runs = {}
    for mode in ("ftc", "baseline"):
        raw["controller"]["mode"] = mode
        spec = parse_spec(raw, "biped_joints.yaml (shortened)")
        runs[mode] = metrics(spec, simulate(spec))
    return runs


def test_biped_ftc_settles_estimates_the_faults_and_beats_the_baseline_fivefold(biped_runs):
    ftc, baseline = biped_runs["ftc"], biped_runs["baseline"]
    ratio = baseline["tracking_rms_steady"] / ftc["tracking_rms_steady"]
    print(
        f"biped steady joint RMS: ftc {ftc['tracking_rms_steady']:.4f} rad, baseline "
        f"{baseline['tracking_rms_steady']:.4f} rad, ratio {ratio:.1f}; settling {ftc['settling_time_s']} s"
    )
    assert ftc["settling_time_s"] <= 2.0
    assert baseline["settling_time_s"] > 2.0
    assert ratio >= 5.0
    assert ftc["verified_hinf_norm"] <= ftc["rho"] * (1 + 1e-4)
    for name, error in ftc["actuator_fault_estimation_rms_steady"].items():
        assert error < 0.2 * ftc["lumped_actuator_fault_rms"][name]
    for name, error in ftc["sensor_fault_estimation_rms_steady"].items():
        assert error < 0.25 * ftc["sensor_fault_rms"][name]


def test_spec_errors_name_the_file_and_the_field():
    raw = yaml.safe_load((SPECS / "uav_helix.yaml").read_text())
    raw["controller"]["synthesis"]["Q3"] = 1.0
    with pytest.raises(SpecError, match=r"my.yaml: controller.synthesis.Q3: unknown field"):
        parse_spec(raw, "my.yaml")
    raw = yaml.safe_load((SPECS / "biped_joints.yaml").read_text())
    raw["sensor_faults"][0]["dof"] = "l_elbow"
    with pytest.raises(SpecError, match="sensor_faults\\[0\\].dof: unknown DOF 'l_elbow'"):
        parse_spec(raw, "b.yaml")


def test_cli_writes_metrics_and_plots(tmp_path, monkeypatch):
    monkeypatch.setenv("URTS_CACHE_DIR", str(tmp_path / "gains"))
    raw = yaml.safe_load((SPECS / "uav_helix.yaml").read_text())
    raw["duration"] = 0.5
    spec_path = tmp_path / "short.yaml"
    spec_path.write_text(yaml.safe_dump(raw))
    assert main([str(spec_path), "--out", str(tmp_path / "out")]) == 0
    written = json.loads((tmp_path / "out" / "metrics.json").read_text())
    for key in (
        "per_dof",
        "settling_time_s",
        "sensor_fault_estimation_rms_steady",
        "control_effort_rms",
        "rho",
        "verified_hinf_norm",
        "synthesis_time_s",
    ):
        assert key in written
    assert sorted(Path(p).name for p in written["plots"]) == ["faults.png", "inputs.png", "tracking.png"]
    assert all((tmp_path / "out" / name).stat().st_size > 1000 for name in ("faults.png", "inputs.png", "tracking.png"))
    assert np.isfinite(written["tracking_rms"])
    attenuation = written["attenuation"]  # rho's figures per channel, continuous and at the control period
    assert attenuation["period_s"] == raw["controller"]["period"] and attenuation["rho"] == written["rho"]
    for loop in ("continuous", "sampled"):
        channels = attenuation[loop]
        assert 0 < max(channels["from_disturbance"], channels["from_noise"]) <= channels["total"] * (1 + 1e-4)
