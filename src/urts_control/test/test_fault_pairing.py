"""Each fault estimate is paired with its own fault, whatever order the spec lists the faults in (issue 14, item 2).

The controller stacks the sensor-fault channels by measurement row; a spec may list them in any order. These
runs list them against that order (reverse joint order) next to actuator faults, and
check that every reported estimate follows its own fault and not one of the others.
"""

from pathlib import Path

import numpy as np
import pytest
import yaml

from urts_common.signals import make_profile
from urts_control.core.augmented_system import agent_error_system, sensor_fault_channels
from urts_control.core.deployment import ControllerParams, design_spec
from urts_control.simulate import metrics, parse_spec, simulate

SPECS = Path(__file__).resolve().parents[1] / "specs"


def _sine(amplitude, frequency, phase=0.0):
    return {"kind": "sine", "amplitude": amplitude, "frequency": frequency, "phase": phase}


def _square(amplitude, period):
    return {"kind": "square", "amplitude": amplitude, "period": period, "sharpness": 5.0}


# spec file, sensor faults (signal, dof, profile) out of row order, actuator faults (d1) out of DOF order
CASES = {
    "biped: r_knee before l_hip_pitch (the issue's spec)": (
        "biped_joints.yaml",
        [("position", "r_knee", _square(0.1, 3.0)), ("position", "l_hip_pitch", _sine(0.08, 0.3))],
        None,
    ),
    "biped: four faults in reverse joint order, actuator faults on r_knee and l_hip_pitch": (
        "biped_joints.yaml",
        [
            ("position", "r_ankle_pitch", _sine(0.05, 0.2)),
            ("position", "r_knee", _square(0.1, 3.0)),
            ("position", "l_knee", _sine(0.08, 0.3, 1.0)),
            ("position", "l_hip_roll", _sine(0.06, 0.5)),
        ],
        {"r_knee": _sine(2.0, 0.7), "l_hip_pitch": _sine(1.5, 0.4)},
    ),
    "uav: z, y, x position faults, actuator faults on z and x": (
        "uav_helix.yaml",
        [
            ("position", "z", _square(0.3, 4.0)),
            ("position", "y", _sine(0.2, 0.3)),
            ("position", "x", _sine(0.15, 0.5, 1.5)),
        ],
        {"z": _sine(2.0, 0.5), "x": _sine(1.0, 0.3)},
    ),
}


def _rms(values):
    return float(np.sqrt(np.mean(np.square(values))))


@pytest.fixture(scope="module")
def runs(private_gain_cache):
    """4 s of each case: the spec, its time histories and its metrics."""
    results = {}
    for name, (spec_file, sensor_faults, disturbance) in CASES.items():
        raw = yaml.safe_load((SPECS / spec_file).read_text())
        raw["duration"] = 4.0
        # from the second sample: the integral from velocity starts at the first measured pose, and a position
        # fault there is an offset no estimate can tell from the pose (docs/control.md, section 9)
        raw["sensor_faults"] = [
            {"signal": s, "dof": d, "profile": {**p, "start": raw["controller"]["period"]}} for s, d, p in sensor_faults
        ]
        if disturbance is not None:
            raw["disturbance"] = disturbance
        spec = parse_spec(raw, f"{spec_file} ({name})")
        history = simulate(spec)
        results[name] = (spec, history, metrics(spec, history))
    return results


@pytest.mark.parametrize("case", CASES)
def test_each_sensor_fault_estimate_follows_its_own_fault(runs, case):
    spec, history, m = runs[case]
    steady = history["t"] >= spec.steady_after
    labels = [f"{signal}.{spec.dof_names[dof]}" for signal, dof, _ in spec.sensor_faults]
    truth, estimate = history["f2"][steady], history["f2_hat"][steady]
    for j, (label, (_, _, profile)) in enumerate(zip(labels, spec.sensor_faults)):
        injected = np.array([make_profile(profile)(t) for t in history["t"][steady]])
        np.testing.assert_allclose(truth[:, j], injected, atol=1e-12, err_msg=label)
        own = _rms(truth[:, j] - estimate[:, j])
        others = {labels[k]: _rms(truth[:, k] - estimate[:, j]) for k in range(len(labels)) if k != j}
        print(
            f"{label}: fault RMS {_rms(truth[:, j]):.4f}, estimate error {own:.4f}, against the others "
            + ", ".join(f"{other} {error:.4f}" for other, error in others.items())
        )
        assert m["sensor_fault_estimation_rms_steady"][label] == pytest.approx(own)
        assert own < 0.3 * _rms(truth[:, j]), label
        assert own < 0.5 * min(others.values()), label


@pytest.mark.parametrize("case", CASES)
def test_each_actuator_fault_estimate_follows_its_own_fault(runs, case):
    spec, history, m = runs[case]
    steady = history["t"] >= spec.steady_after
    names = spec.dof_names
    lumped, estimate = history["d1_lumped"][steady], history["d1_hat"][steady]
    for i in spec.disturbance:
        own = _rms(lumped[:, i] - estimate[:, i])
        others = [_rms(lumped[:, k] - estimate[:, i]) for k in spec.disturbance if k != i]
        assert m["actuator_fault_estimation_rms_steady"][names[i]] == pytest.approx(own)
        assert own < 0.5 * min(others), names[i]


def test_channels_follow_the_error_systems_f2_order_for_any_listing():
    dofs = ("x", "y", "z")
    rows, channels = sensor_fault_channels(["velocity.x", "position.z", "position.x", "velocity.y"], dofs, np.eye(3))
    assert rows == (3, 5, 6, 7)  # row a*n + i of C = C0 (x) I_3: position rows 3-5, velocity rows 6-8
    assert channels == (2, 1, 0, 3)
    aug = agent_error_system(3, np.eye(3), sensor_fault_rows=rows)
    f2_now = aug.state_labels[aug.f2][: aug.n_sensor_faults]  # f2(t), the block ObserverPid.sensor_fault reads
    assert [f2_now[c] for c in channels] == ["f2[y6](t-0h)", "f2[y5](t-0h)", "f2[y3](t-0h)", "f2[y7](t-0h)"]
    with pytest.raises(ValueError, match="same measured signal"):
        sensor_fault_channels(["position.x", "position.x"], dofs, np.eye(3))
    with pytest.raises(ValueError, match="'velocity.x': no row of C0"):
        sensor_fault_channels(["velocity.x"], dofs, np.eye(3)[:2])


def test_the_node_names_its_published_channels_in_the_estimates_order():
    parameters = ControllerParams.for_kind("biped", sensor_faults=("position.r_knee", "position.l_hip_pitch"))
    spec, channels = design_spec("biped", parameters)
    assert spec.sensor_fault_rows == (14, 21)
    assert channels == ("position.l_hip_pitch", "position.r_knee")
