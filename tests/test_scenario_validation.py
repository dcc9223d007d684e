"""Bad scenarios exit 2 from the launcher, naming the file, the field and the reason, and start nothing."""
import textwrap

import pytest
import yaml

from support import DEFAULT_SCENARIO, run_launcher
from urts_common.scenario import ScenarioError, load_scenario, parse_scenario


def default_data():
    return yaml.safe_load(DEFAULT_SCENARIO.read_text())


def write(tmp_path, data, name="bad.yaml"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def mutate(edit):
    data = default_data()
    edit(data)
    return data


BAD_CASES = {
    "syntax": ("area: [unclosed\n", "", "YAML syntax error"),
    "empty": ("", "", "empty"),
    "missing_field": (mutate(lambda d: d.pop("area")), "area", "missing required field"),
    "missing_nested": (mutate(lambda d: d["teams"][0]["agents"][0].pop("spawn")), "teams[0].agents[0].spawn",
                       "missing required field"),
    "unknown_field": (mutate(lambda d: d.update(colour="red")), "colour", "unknown field"),
    "unknown_nested_field": (mutate(lambda d: d["physics"].update(tick=1)), "physics.tick", "unknown field"),
    "wrong_type": (mutate(lambda d: d["physics"].update(dt="fast")), "physics.dt", "must be a number"),
    "negative_size": (mutate(lambda d: d["area"].update(size=[-20.0, 20.0])), "area.size[0]", "must be positive"),
    "victim_outside": (mutate(lambda d: d["victims"][0].update(position=[25.0, 3.0])), "victims[0].position",
                       "outside"),
    "obstacle_outside": (mutate(lambda d: d["obstacles"][0].update(center=[19.8, 6.0])), "obstacles[0]",
                         "outside"),
    "overlapping_spawns": (mutate(lambda d: d["teams"][0]["agents"][2].update(spawn=[3.1, 1.6, 0.0])),
                           "teams[0].agents[2].spawn", "overlaps /team_1/biped_2"),
    "unknown_agent_type": (mutate(lambda d: d["teams"][0]["agents"][1].update(type="rover")),
                           "teams[0].agents[1].type", "unknown value 'rover'"),
    "unknown_fault_agent": (mutate(lambda d: d["faults"][0].update(agent="/team_9/uav")), "faults[0].agent",
                            "no agent"),
    "bad_profile": (mutate(lambda d: d["faults"][0]["profile"].update(kind="zigzag")), "faults[0].profile.kind",
                    "unknown profile"),
    "unknown_model_param": (mutate(lambda d: d["teams"][0]["agents"][0]["params"].update(wingspan=2.0)),
                            "teams[0].agents[0].params.wingspan", "unknown uav model parameter"),
    "biped_armature": (mutate(lambda d: d["teams"][0]["agents"][1].setdefault("params", {}).update(joint_armature=0.01)),
                       "teams[0].agents[1].params.joint_armature", "no rotor-inertia model"),
    "unknown_biped_actuation": (mutate(lambda d: d["control"].update(biped_actuation="hydraulic")),
                                "control.biped_actuation", "unknown value 'hydraulic'"),
    "two_uavs": (mutate(lambda d: d["teams"][0]["agents"][1].update(type="uav")), "teams[0].agents[1].type",
                 "exactly one UAV"),
    "sensor_channel_out_of_range": (mutate(lambda d: d["faults"][0].update(channels=[17])), "faults[0].channels",
                                    "channel 17 is out of range: a uav's measurement has 12 channels"),
    "actuator_channel_out_of_range": (mutate(lambda d: d["faults"][0].update(target="actuator", channels=[0, 4])),
                                      "faults[0].channels", "channel 4 is out of range: a uav's command has 4"),
    "huge_area": (mutate(lambda d: d["area"].update(size=[1e9, 1e9])), "area.size", "at most 1000 m"),
    "too_many_cells": (mutate(lambda d: d["area"].update(size=[900.0, 900.0], map_resolution=0.1)),
                       "area.map_resolution", "at most 4,000,000"),
    "depot_outside": (mutate(lambda d: d["teams"][0].update(depot=[30.0, 1.0])), "teams[0].depot", "outside"),
    "depot_in_an_obstacle": (mutate(lambda d: d["teams"][0].update(depot=[8.0, 6.0])), "teams[0].depot",
                             "inside (or within 0.3 m of) obstacles[0]"),
}


@pytest.mark.parametrize("name", ["default", "short", "paper"])
def test_every_shipped_scenario_is_valid(name):
    scenario = load_scenario(str(DEFAULT_SCENARIO.parent / f"{name}.yaml"))
    assert scenario.name == name and all(team.depot is not None for team in scenario.teams)


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_parser_names_field_and_reason(tmp_path, case):
    data, field, reason = BAD_CASES[case]
    path = write(tmp_path, data)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    text = str(err.value)
    assert str(path) in text
    assert field in text, text
    assert reason in text, text


@pytest.mark.parametrize("case", ["syntax", "empty", "missing_field", "wrong_type", "negative_size",
                                  "victim_outside", "obstacle_outside", "overlapping_spawns",
                                  "unknown_agent_type", "unknown_field"])
def test_launcher_exits_2_and_starts_nothing(tmp_path, ros_env, case):
    data, field, reason = BAD_CASES[case]
    path = write(tmp_path, data)
    result = run_launcher(path, "--duration", "1", env=ros_env, timeout=30)
    assert result.returncode == 2, result.stdout + result.stderr
    assert str(path) in result.stderr and field in result.stderr and reason in result.stderr
    assert "nothing started" in result.stderr
    assert "started" not in result.stdout


def test_all_problems_reported_at_once(tmp_path):
    def edit(d):
        d["physics"]["dt"] = -1
        d["victims"][1]["position"] = [50, 50]
    with pytest.raises(ScenarioError) as err:
        load_scenario(write(tmp_path, mutate(edit)))
    fields = [f for f, _ in err.value.problems]
    assert "physics.dt" in fields and "victims[1].position" in fields


def test_missing_file_and_bad_arguments(tmp_path, ros_env):
    result = run_launcher(tmp_path / "nope.yaml", env=ros_env)
    assert result.returncode == 2 and "cannot read the file" in result.stderr
    result = run_launcher("--duration", "-3", env=ros_env)
    assert result.returncode == 2 and "--duration" in result.stderr
    result = run_launcher("--record-topics", "/clock,team_1/uav/odom", "--out", str(tmp_path / "run"), env=ros_env)
    assert result.returncode == 2 and "team_1/uav/odom: topic names must be absolute" in result.stderr
    result = run_launcher("--no-record", "--record-topics", "/clock", env=ros_env)
    assert result.returncode == 2 and "exclude each other" in result.stderr
    assert not (tmp_path / "run").exists()  # nothing started, nothing written


def test_a_broken_team_is_reported_once_not_echoed_by_the_faults_that_name_its_agents(tmp_path):
    data = mutate(lambda d: d["teams"][0]["agents"][0].update(spawn="here"))
    with pytest.raises(ScenarioError) as err:
        load_scenario(write(tmp_path, data))
    fields = [f for f, _ in err.value.problems]
    assert "teams[0].agents[0].spawn" in fields and not [f for f in fields if f.startswith("faults")], fields


def test_a_biped_fault_indexes_its_24_measurements_and_12_joint_targets(tmp_path):
    def biped_fault(target, channels):
        return mutate(lambda d: d["faults"].append({"agent": "/team_1/biped_2", "target": target,
                                                    "channels": channels, "profile": {"kind": "bias", "value": 0.1}}))
    assert load_scenario(write(tmp_path, biped_fault("sensor", [23]), "ok.yaml")).faults[-1].channels == (23,)
    with pytest.raises(ScenarioError, match="channel 12 is out of range: a biped's command has 12"):
        load_scenario(write(tmp_path, biped_fault("actuator", [12])))


def test_default_scenario_is_the_documented_team():
    s = load_scenario(DEFAULT_SCENARIO)
    assert [a.namespace for a in s.agents()] == ["/team_1/uav", "/team_1/biped_2", "/team_1/biped_3"]
    assert (s.area.size_x, s.area.size_y) == (20.0, 20.0)
    assert len(s.victims) == 3 and len(s.obstacles) >= 2
    assert s.physics.steps_per_control == 10
    assert s.control.biped_actuation == "servo"


def test_biped_actuation_defaults_to_servo_and_accepts_torque():
    data = default_data()
    data["control"].pop("biped_actuation")
    assert parse_scenario(data).control.biped_actuation == "servo"
    data["control"]["biped_actuation"] = "torque"
    assert parse_scenario(data).control.biped_actuation == "torque"


def test_multi_team_numbering():
    data = default_data()
    team2 = yaml.safe_load(textwrap.dedent("""
        agents:
          - {type: uav, spawn: [18.0, 18.0, 0.0]}
          - {type: biped, spawn: [17.0, 18.0, 0.0]}
    """))
    data["teams"].append(team2)
    s = parse_scenario(data)
    assert [a.namespace for a in s.teams[1].agents] == ["/team_2/uav", "/team_2/biped_2"]
