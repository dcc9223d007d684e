"""Bad scenarios exit 2 from the launcher, naming the file, the field and the reason, and start nothing."""

import math
import textwrap

import pytest
import yaml
from support import DEFAULT_SCENARIO, run_launcher

from urts_common.scenario import ScenarioError, load_scenario, parse_scenario


def default_data():
    return yaml.safe_load(DEFAULT_SCENARIO.read_text())


def write(tmp_path, data, name="bad.yaml"):
    path = tmp_path / name
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def mutate(edit):
    data = default_data()
    edit(data)
    return data


def edit_text(old, new):
    """The default scenario's text with ``old`` (which it holds once) replaced: YAML's own spellings such as
    ``.nan`` and ``.inf``, as a user would type them."""
    text = DEFAULT_SCENARIO.read_text()
    assert text.count(old) == 1, old
    return text.replace(old, new)


def set_profile(profile):
    return mutate(lambda d: d["faults"][0].update(profile=profile))


def set_vertices(vertices):
    return mutate(lambda d: d["obstacles"][2].update(vertices=vertices))


def uav(d):
    return d["teams"][0]["agents"][0]


def biped(d, k=1):
    return d["teams"][0]["agents"][k]


def disable_fault(**changes):
    return {"agent": "/team_1/biped_2", "target": "agent", "kind": "disable", "start": 10.0, **changes}


def add_disable(**changes):
    return mutate(lambda d: d["faults"].append(disable_fault(**changes)))


#: A five-pointed star around (16, 4): every turn the same way, like a convex polygon, but it winds twice.
STAR = [
    [round(16.0 + math.cos(math.radians(90 + 144 * i)), 6), round(4.0 + math.sin(math.radians(90 + 144 * i)), 6)]
    for i in range(5)
]


BAD_CASES = {
    "syntax": ("area: [unclosed\n", "", "YAML syntax error"),
    "empty": ("", "", "empty"),
    "missing_field": (mutate(lambda d: d.pop("area")), "area", "missing required field"),
    "missing_nested": (
        mutate(lambda d: d["teams"][0]["agents"][0].pop("spawn")),
        "teams[0].agents[0].spawn",
        "missing required field",
    ),
    "unknown_field": (mutate(lambda d: d.update(colour="red")), "colour", "unknown field"),
    "unknown_nested_field": (mutate(lambda d: d["physics"].update(tick=1)), "physics.tick", "unknown field"),
    "wrong_type": (mutate(lambda d: d["physics"].update(dt="fast")), "physics.dt", "must be a number"),
    "negative_size": (mutate(lambda d: d["area"].update(size=[-20.0, 20.0])), "area.size[0]", "must be positive"),
    "victim_outside": (
        mutate(lambda d: d["victims"][0].update(position=[25.0, 3.0])),
        "victims[0].position",
        "outside",
    ),
    "obstacle_outside": (mutate(lambda d: d["obstacles"][0].update(center=[19.8, 6.0])), "obstacles[0]", "outside"),
    "overlapping_spawns": (
        mutate(lambda d: d["teams"][0]["agents"][2].update(spawn=[3.1, 1.6, 0.0])),
        "teams[0].agents[2].spawn",
        "overlaps /team_1/biped_2",
    ),
    "unknown_agent_type": (
        mutate(lambda d: d["teams"][0]["agents"][1].update(type="rover")),
        "teams[0].agents[1].type",
        "unknown value 'rover'",
    ),
    "unknown_fault_agent": (
        mutate(lambda d: d["faults"][0].update(agent="/team_9/uav")),
        "faults[0].agent",
        "no agent",
    ),
    "bad_profile": (
        mutate(lambda d: d["faults"][0]["profile"].update(kind="zigzag")),
        "faults[0].profile.kind",
        "unknown profile",
    ),
    "unknown_model_param": (
        mutate(lambda d: d["teams"][0]["agents"][0]["params"].update(wingspan=2.0)),
        "teams[0].agents[0].params.wingspan",
        "unknown uav model parameter",
    ),
    "biped_armature": (
        mutate(lambda d: biped(d).setdefault("params", {}).update(joint_armature=0.01)),
        "teams[0].agents[1].params.joint_armature",
        "no rotor-inertia model",
    ),
    "unknown_biped_actuation": (
        mutate(lambda d: d["control"].update(biped_actuation="hydraulic")),
        "control.biped_actuation",
        "unknown value 'hydraulic'",
    ),
    "two_uavs": (
        mutate(lambda d: d["teams"][0]["agents"][1].update(type="uav")),
        "teams[0].agents[1].type",
        "exactly one UAV",
    ),
    "sensor_channel_out_of_range": (
        mutate(lambda d: d["faults"][0].update(channels=[17])),
        "faults[0].channels",
        "channel 17 is out of range: a uav's measurement has 12 channels",
    ),
    "actuator_channel_out_of_range": (
        mutate(lambda d: d["faults"][0].update(target="actuator", channels=[0, 4])),
        "faults[0].channels",
        "channel 4 is out of range: a uav's command has 4",
    ),
    "huge_area": (mutate(lambda d: d["area"].update(size=[1e9, 1e9])), "area.size", "at most 1000 m"),
    "too_many_cells": (
        mutate(lambda d: d["area"].update(size=[900.0, 900.0], map_resolution=0.1)),
        "area.map_resolution",
        "at most 4,000,000",
    ),
    "depot_outside": (mutate(lambda d: d["teams"][0].update(depot=[30.0, 1.0])), "teams[0].depot", "outside"),
    "depot_in_an_obstacle": (
        mutate(lambda d: d["teams"][0].update(depot=[8.0, 6.0])),
        "teams[0].depot",
        "inside (or within 0.3 m of) obstacles[0]",
    ),
    # YAML syntax and encoding
    "syntax_tab": ("area:\n\tsize: [20.0, 20.0]\n", "", "YAML syntax error at line 2, column 1"),
    "two_documents": ("name: a\n---\nname: b\n", "", "YAML syntax error at line 2"),
    "not_utf8": (b"name: caf\xe9\n", "", "not a text file: byte 9 is not UTF-8"),
    "nested_too_deeply": ("name: " + "[" * 5000 + "]" * 5000 + "\n", "", "nested too deeply"),
    "not_a_mapping": ("- area\n- teams\n", "", "must be a mapping, got list"),
    # types
    "null_required": (mutate(lambda d: d["area"].update(size=None)), "area.size", "must have a value, got nothing"),
    "null_spawn": (mutate(lambda d: uav(d).update(spawn=None)), "teams[0].agents[0].spawn", "must have a value"),
    "null_obstacle_type": (
        mutate(lambda d: d["obstacles"][0].update(type=None)),
        "obstacles[0].type",
        "must have a value",
    ),
    "bool_as_number": (mutate(lambda d: d.update(duration=True)), "duration", "must be a number, got bool True"),
    "string_channel": (
        mutate(lambda d: d["faults"][0].update(channels=["0"])),
        "faults[0].channels",
        "must be a list of channel indices",
    ),
    "list_for_scalar_param": (
        mutate(lambda d: uav(d)["params"].update(mass=[1.0, 2.0])),
        "teams[0].agents[0].params.mass",
        "must be numeric, got list",
    ),
    "short_vector_param": (
        mutate(lambda d: uav(d)["params"].update(inertia=[0.03])),
        "teams[0].agents[0].params.inertia",
        "must be a list of 3 numbers",
    ),
    "scalar_for_vector_param": (
        mutate(lambda d: biped(d)["params"].update(leg_masses=1.0)),
        "teams[0].agents[1].params.leg_masses",
        "must be a list of 6 numbers, got float",
    ),
    "profile_kind_not_a_string": (
        set_profile({"kind": {"sum": 1}}),
        "faults[0].profile.kind",
        "must be a string, got dict",
    ),
    # NaN, Inf and numbers too large for a float
    "nan_dt": (edit_text("dt: 0.001", "dt: .nan"), "physics.dt", "must be finite, got float nan"),
    "inf_position": (
        edit_text("position: [6.0, 4.0]", "position: [.inf, 4.0]"),
        "victims[0].position[0]",
        "must be a finite number, got float inf",
    ),
    "nan_area_size": (edit_text("size: [20.0, 20.0]", "size: [.nan, 20.0]"), "area.size[0]", "must be a finite number"),
    "inf_obstacle_size": (
        mutate(lambda d: d["obstacles"][0].update(size=[math.inf, 1.0, 1.5])),
        "obstacles[0].size[0]",
        "must be a finite number",
    ),
    "nan_vertex": (
        set_vertices([[math.nan, 12.0], [6.0, 12.5], [5.0, 14.5]]),
        "obstacles[2].vertices[0]",
        "must be finite, got [nan, 12.0]",
    ),
    "huge_integer_vertex": (
        set_vertices([[10**400, 12.0], [6.0, 12.5], [5.0, 14.5]]),
        "obstacles[2].vertices[0]",
        "must be finite",
    ),
    "huge_integer_duration": (mutate(lambda d: d.update(duration=10**400)), "duration", "must be finite"),
    "nan_model_param": (
        mutate(lambda d: uav(d)["params"].update(mass=math.nan)),
        "teams[0].agents[0].params.mass",
        "must be finite",
    ),
    "inf_profile_value": (edit_text("value: 0.5", "value: -.inf"), "faults[0].profile.value", "must be finite"),
    "nan_square_period": (
        set_profile({"kind": "square", "period": math.nan}),
        "faults[0].profile.period",
        "must be finite",
    ),
    # ranges
    "negative_seed": (mutate(lambda d: d.update(seed=-1)), "seed", "must be at least 0"),
    "dt_too_small": (
        mutate(lambda d: d["physics"].update(dt=1e-300, control_period=1e10)),
        "physics.dt",
        "must be 1e-05 .. 0.1 s",
    ),
    "period_shorter_than_dt": (
        mutate(lambda d: d["physics"].update(dt=0.1, control_period=1e-8)),
        "physics.control_period",
        "must be at least physics.dt",
    ),
    "too_many_steps_per_control": (
        mutate(lambda d: d["physics"].update(dt=1e-5, control_period=1.0)),
        "physics.control_period",
        "at most 10,000",
    ),
    "solver_iterations_huge": (
        mutate(lambda d: d["physics"].update(solver_iterations=10**30)),
        "physics.solver_iterations",
        "must be at most 10000",
    ),
    "gust_period_too_short": (
        mutate(lambda d: d["wind"].update(gust_period=1e-310)),
        "wind.gust_period",
        "at least two physics steps",
    ),
    "link_drop_certain": (mutate(lambda d: d.update(links={"drop": 1.0})), "links.drop", "must be below 1"),
    "link_drop_negative": (mutate(lambda d: d.update(links={"drop": -0.1})), "links.drop", "must not be negative"),
    "link_delay_nan": (mutate(lambda d: d.update(links={"delay": float("nan")})), "links.delay", "must be finite"),
    "link_delay_huge": (mutate(lambda d: d.update(links={"delay": 60.0})), "links.delay", "at most 5 s"),
    "link_unknown_field": (mutate(lambda d: d.update(links={"jitter": 0.1})), "links", "jitter"),
    "fov_over_360": (
        mutate(lambda d: biped(d)["sensor"].update(fov_deg=720.0)),
        "teams[0].agents[1].sensor.fov_deg",
        "at most 360",
    ),
    "profile_overflows": (
        set_profile({"kind": "sine", "amplitude": 1e308, "offset": 1e308}),
        "faults[0].profile",
        "beyond floating point",
    ),
    "attack_rise_too_short": (
        mutate(lambda d: d["faults"][0]["profile"].update(rise=1e-310)),
        "faults[0].profile",
        "is nan at t = 20 s",
    ),
    # unknown fields
    "unknown_obstacle_field": (
        mutate(lambda d: d["obstacles"][0].update(colour="red")),
        "obstacles[0].colour",
        "unknown field",
    ),
    "unknown_sensor_field": (
        mutate(lambda d: uav(d)["sensor"].update(zoom=2)),
        "teams[0].agents[0].sensor.zoom",
        "unknown field",
    ),
    "non_string_profile_field": (
        set_profile({"kind": "sum", "terms": [{"kind": "bias"}], 1: 2, "a": 3}),
        "faults[0].profile",
        "field names must be strings, got int 1",
    ),
    # unknown agents
    "fault_names_a_missing_biped": (
        mutate(lambda d: d["faults"][0].update(agent="/team_1/biped_4")),
        "faults[0].agent",
        "no agent '/team_1/biped_4'",
    ),
    # channel indices
    "negative_channel": (mutate(lambda d: d["faults"][0].update(channels=[-1])), "faults[0].channels", "integers >= 0"),
    "duplicate_channel": (
        mutate(lambda d: d["faults"][0].update(channels=[0, 3, 0])),
        "faults[0].channels",
        "channel 0 is listed twice",
    ),
    "biped_sensor_channel_out_of_range": (
        mutate(lambda d: d["faults"][0].update(agent="/team_1/biped_3", channels=[24])),
        "faults[0].channels",
        "channel 24 is out of range: a biped's measurement has 24 channels",
    ),
    # impossible geometry
    "victim_inside_obstacle": (
        mutate(lambda d: d["victims"][0].update(position=[8.0, 6.0])),
        "victims[0].position",
        "is inside obstacles[0]",
    ),
    "victim_inside_polygon": (
        mutate(lambda d: d["victims"][0].update(position=[5.0, 13.0])),
        "victims[0].position",
        "is inside obstacles[2]",
    ),
    "obstacle_index_after_a_broken_one": (
        mutate(lambda d: (d["obstacles"][0].update(size="big"), d["victims"][0].update(position=[13.0, 13.0]))),
        "victims[0].position",
        "is inside obstacles[1]",
    ),
    "spawn_inside_obstacle": (
        mutate(lambda d: uav(d).update(spawn=[8.0, 6.0, 0.0])),
        "teams[0].agents[0].spawn",
        "is inside (or within 0.3 m of) obstacles[0]",
    ),
    "spawn_outside_area": (
        mutate(lambda d: biped(d, 2).update(spawn=[-1.0, 3.0, 0.0])),
        "teams[0].agents[2].spawn",
        "is outside the area",
    ),
    "zero_size_obstacle": (
        mutate(lambda d: d["obstacles"][0].update(size=[0.0, 1.0, 1.5])),
        "obstacles[0].size[0]",
        "must be positive",
    ),
    "negative_obstacle_height": (
        mutate(lambda d: d["obstacles"][2].update(height=-1.0)),
        "obstacles[2].height",
        "must be positive",
    ),
    "too_thin_obstacle": (
        mutate(lambda d: d["obstacles"][0].update(size=[1e-157, 1.0, 1.5])),
        "obstacles[0].size[0]",
        "must be at least 0.01 m",
    ),
    "repeated_vertex": (
        set_vertices([[4.0, 12.0], [4.0, 12.0], [6.0, 12.5], [5.0, 14.5]]),
        "obstacles[2].vertices[1]",
        "repeats vertices[0]",
    ),
    "flat_polygon": (set_vertices([[4.0, 12.0], [5.0, 12.0], [6.0, 12.0]]), "obstacles[2].vertices", "has no area"),
    "star_polygon": (set_vertices(STAR), "obstacles[2].vertices", "must be convex"),
    # sizes
    "zero_area_side": (mutate(lambda d: d["area"].update(size=[0.0, 20.0])), "area.size[0]", "must be positive"),
    "tiny_map_resolution": (
        mutate(lambda d: d["area"].update(map_resolution=1e-310)),
        "area.map_resolution",
        "too many cells",
    ),
    "map_resolution_coarser_than_area": (
        mutate(lambda d: d["area"].update(map_resolution=50.0)),
        "area.map_resolution",
        "coarser than the area",
    ),
    "duplicate_victim_id": (
        mutate(lambda d: d["victims"][1].update(id="victim_1")),
        "victims[1].id",
        "duplicate victim id 'victim_1'",
    ),
    # faults on a whole agent
    "disable_with_channels": (
        add_disable(channels=[0]),
        "faults[1].channels",
        "unknown field (allowed: agent, target, kind, start)",
    ),
    "unknown_agent_fault_kind": (add_disable(kind="explode"), "faults[1].kind", "unknown value 'explode'"),
    "disable_without_start": (add_disable(start=None), "faults[1].start", "must have a value"),
    "disable_after_the_end": (add_disable(start=300.0), "faults[1].start", "is not before the end of the run"),
    "disable_twice": (
        mutate(lambda d: d["faults"].extend([disable_fault(), disable_fault(start=20.0)])),
        "faults[2].agent",
        "disabled by an earlier fault already",
    ),
}


@pytest.mark.parametrize("name", ["default", "short", "paper", "lost_agent", "degraded_links"])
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


@pytest.mark.parametrize(
    "case",
    [
        "syntax",
        "empty",
        "missing_field",
        "wrong_type",
        "negative_size",
        "victim_outside",
        "obstacle_outside",
        "overlapping_spawns",
        "unknown_agent_type",
        "unknown_field",
        # these were tracebacks, not exit 2, before the loader caught them
        "not_utf8",
        "tiny_map_resolution",
        "repeated_vertex",
        "non_string_profile_field",
    ],
)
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
    result = run_launcher("--only", "ground,team_9", "--out", str(tmp_path / "run"), env=ros_env)
    assert result.returncode == 2 and "--only: no part team_9 in this scenario" in result.stderr
    assert "nothing started" in result.stderr and "started" not in result.stdout
    assert not (tmp_path / "run").exists()  # nothing started, nothing written


def test_a_broken_team_is_reported_once_not_echoed_by_the_faults_that_name_its_agents(tmp_path):
    data = mutate(lambda d: d["teams"][0]["agents"][0].update(spawn="here"))
    with pytest.raises(ScenarioError) as err:
        load_scenario(write(tmp_path, data))
    fields = [f for f, _ in err.value.problems]
    assert "teams[0].agents[0].spawn" in fields and not [f for f in fields if f.startswith("faults")], fields


@pytest.mark.parametrize(
    "edit, problems",
    [
        # a null spawn, not "a team needs one agent of type uav" nor "no agent" for the fault on that UAV
        (lambda d: uav(d).update(spawn=None), [("teams[0].agents[0].spawn", "must have a value, got nothing (null)")]),
        # two bad victims, not also "duplicate victim id None"
        (
            lambda d: d.update(victims=[1, 2]),
            [("victims[0]", "must be a mapping, got int 1"), ("victims[1]", "must be a mapping, got int 2")],
        ),
        # missing vertices, not also "a polygon needs at least 3 vertices, got 0"
        (lambda d: d["obstacles"][2].pop("vertices"), [("obstacles[2].vertices", "missing required field")]),
        # a null area once, not also "must be a mapping"
        (lambda d: d.update(area=None), [("area", "must have a value, got nothing (null)")]),
        # an invalid physics.dt, not also "control_period must be a whole multiple" of the default dt
        (lambda d: d["physics"].update(dt=-1.0, control_period=0.0155), [("physics.dt", "must be positive, got -1.0")]),
    ],
    ids=["null_spawn", "victims_not_mappings", "missing_vertices", "null_area", "bad_dt"],
)
def test_each_problem_is_reported_once_without_echoes(edit, problems):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(mutate(edit))
    assert err.value.problems == problems


def test_optional_fields_left_empty_take_their_defaults():
    def edit(d):
        d.update(name=None, seed=None, duration=None, faults=None)
        d["physics"]["dt"] = None
        uav(d).update(params=None, flight_altitude=None)

    s = parse_scenario(mutate(edit))
    assert (s.name, s.seed, s.duration, s.physics.dt, s.faults) == ("unnamed", 0, 120.0, 0.001, ())
    assert s.agent("/team_1/uav").flight_altitude == 5.0


def test_a_ramp_may_run_on_forever():
    s = parse_scenario(set_profile({"kind": "ramp", "slope": 0.01, "start": 5.0, "stop": math.inf}))
    assert s.faults[0].profile["stop"] == math.inf


def test_a_biped_fault_indexes_its_24_measurements_and_12_joint_targets(tmp_path):
    def biped_fault(target, channels):
        return mutate(
            lambda d: d["faults"].append(
                {
                    "agent": "/team_1/biped_2",
                    "target": target,
                    "channels": channels,
                    "profile": {"kind": "bias", "value": 0.1},
                }
            )
        )

    assert load_scenario(write(tmp_path, biped_fault("sensor", [23]), "ok.yaml")).faults[-1].channels == (23,)
    with pytest.raises(ScenarioError, match="channel 12 is out of range: a biped's command has 12"):
        load_scenario(write(tmp_path, biped_fault("actuator", [12])))


def test_a_disable_fault_is_kept_apart_from_the_signal_faults(tmp_path):
    s = load_scenario(write(tmp_path, add_disable(), "ok.yaml"))
    assert [f.target for f in s.faults] == ["sensor"] and s.disabled_at("/team_1/biped_2") == 10.0
    assert s.disabled_at("/team_1/uav") is None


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
    team2 = yaml.safe_load(
        textwrap.dedent("""
        agents:
          - {type: uav, spawn: [18.0, 18.0, 0.0]}
          - {type: biped, spawn: [17.0, 18.0, 0.0]}
    """)
    )
    data["teams"].append(team2)
    s = parse_scenario(data)
    assert [a.namespace for a in s.teams[1].agents] == ["/team_2/uav", "/team_2/biped_2"]


def test_a_second_launcher_on_a_domain_in_use_exits_2_and_starts_nothing(tmp_path, ros_env):
    from urts_bringup.domain_lock import lock_domain, release

    held = lock_domain(ros_env["ROS_DOMAIN_ID"], ["team_1"])  # as a launcher running the team would
    try:
        result = run_launcher("--out", str(tmp_path / "run"), env=ros_env)
    finally:
        release(held)
    assert result.returncode == 2, result.stdout + result.stderr
    assert f"ROS_DOMAIN_ID={ros_env['ROS_DOMAIN_ID']} already runs the team_1 part" in result.stderr
    assert "--domain-id" in result.stderr and "nothing started" in result.stderr and "started" not in result.stdout
    assert not (tmp_path / "run").exists()
