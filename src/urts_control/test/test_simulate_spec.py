"""The simulator's spec is checked whole, as the scenario is (urts_common.validation): every problem at once, each
with its file and field, and the CLI exits 2 on it with nothing simulated."""

from pathlib import Path

import pytest
import yaml

from urts_control.simulate import SpecError, load_spec, main, parse_spec

SPECS = Path(__file__).resolve().parents[1] / "specs"


def shipped(name):
    return yaml.safe_load((SPECS / f"{name}.yaml").read_text())


def many_problems():
    raw = shipped("uav_helix")
    raw["duration"] = -1.0
    raw["controller"]["period"] = "fast"
    raw["controller"]["synthesis"]["Q1"]["e"] = [1, 2]
    raw["sensor_faults"][0]["dof"] = "elbow"
    raw["disturbance"]["x"] = {"kind": "sine", "amp": 1.0}
    raw["reference"]["center"] = [0.0, float("nan"), 1.0]
    raw["colour"] = "red"
    return raw


#: what many_problems() gets wrong, by field
MANY_PROBLEMS = {
    "duration": "must be positive, got -1.0",
    "controller.period": "must be a number, got str 'fast'",
    "controller.synthesis.Q1.e": "must be a list of 6 numbers, got 2",
    "sensor_faults[0].dof": "unknown DOF 'elbow' (DOFs: x, y, z, roll, pitch, yaw)",
    "disturbance.x.amp": "unknown field for kind 'sine'",
    "reference.center[1]": "must be a finite number, got float nan",
    "colour": "unknown field (allowed: agent, duration",
}


def test_shipped_specs_are_valid():
    for name in ("uav_helix", "biped_joints"):
        for mode in (None, "ftc", "baseline"):
            spec = load_spec(SPECS / f"{name}.yaml", mode)
            assert spec.mode == (mode or "ftc")


def test_every_problem_is_reported_at_once_with_its_field():
    with pytest.raises(SpecError) as err:
        parse_spec(many_problems(), "bad.yaml")
    assert sorted(f for f, _ in err.value.problems) == sorted(MANY_PROBLEMS)
    lines = str(err.value).splitlines()
    assert len(lines) == len(MANY_PROBLEMS)
    for field, reason in MANY_PROBLEMS.items():
        assert any(line.startswith(f"bad.yaml: {field}: {reason}") for line in lines), (field, lines)


def test_cli_exits_2_with_every_problem_on_stderr_and_simulates_nothing(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(many_problems()))
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "nothing simulated" in err
    for field, reason in MANY_PROBLEMS.items():
        assert f"{path}: {field}: {reason}" in err
    assert not out.exists()


@pytest.mark.parametrize(
    "text, reason",
    [
        ("agent: [unclosed\n", "cannot read YAML"),
        ("", "must be a mapping, got nothing (null)"),
        ("- 1\n", "must be a mapping, got list"),
    ],
)
def test_cli_exits_2_on_a_file_that_is_no_spec(tmp_path, capsys, text, reason):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert main([str(path), "--out", str(tmp_path / "out"), "--controller", "baseline"]) == 2
    assert f"{path}: {reason}" in capsys.readouterr().err
    assert main([str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "out")]) == 2
    assert "missing.yaml: cannot read YAML" in capsys.readouterr().err


def test_an_unknown_agent_is_reported_with_the_fields_that_do_not_depend_on_it():
    raw = shipped("biped_joints")
    raw["agent"] = "rover"
    raw["steady_after"] = "soon"
    raw["controller"]["fault_model"]["p1"] = 1
    with pytest.raises(SpecError) as err:
        parse_spec(raw, "b.yaml")
    assert err.value.problems == [
        ("agent", "must be one of uav, biped, got 'rover'"),
        ("steady_after", "must be a number, got str 'soon'"),
        ("controller.fault_model.p1", "must be at least 2, got 1"),
    ]


def test_two_faults_on_one_measurement_and_a_negative_decay_rate_are_spec_problems():
    raw = shipped("uav_helix")
    raw["sensor_faults"].append(dict(raw["sensor_faults"][0]))
    raw["controller"]["synthesis"]["observer_decay_rate"] = -1.0
    with pytest.raises(SpecError) as err:
        parse_spec(raw, "u.yaml")
    assert [f for f, _ in err.value.problems] == ["controller.synthesis.observer_decay_rate", "sensor_faults"]


def test_optional_sections_left_empty_take_their_defaults():
    raw = shipped("uav_helix")
    for key in ("disturbance", "sensor_faults", "initial_error", "settling_band", "plant"):
        raw[key] = None
    raw["controller"]["fault_model"] = None
    spec = parse_spec(raw, "u.yaml")
    assert spec.disturbance == {} and spec.sensor_faults == [] and spec.plant_params == spec.model_params
    assert spec.design.p1 == 3 and spec.settling_band.tolist() == [0.05] * 6


def test_model_overrides_are_checked_as_the_scenarios_are():
    raw = shipped("biped_joints")
    raw["model"]["overrides"]["joint_armature"] = 0  # no rotor inertia: allowed
    raw["plant"]["overrides"].update(joint_armature=-0.1, joint_damping="x", leg_masses=[1, 2], wheels=4)
    with pytest.raises(SpecError) as err:
        parse_spec(raw, "b.yaml")
    assert [f for f, _ in err.value.problems] == [
        "plant.overrides.wheels",
        "plant.overrides.joint_armature",
        "plant.overrides.joint_damping",
        "plant.overrides.leg_masses",
    ]
    assert err.value.problems[1][1] == "must not be negative, got -0.1"
