"""The ground station's roster without DDS: agents from a namespace list or a scenario, the scenario's depots, and
its altitude and sensors in the search parameters (R = range sin(fov / 2))."""

import numpy as np

from urts_common.scenario import default_scenario_path, load_scenario
from urts_planning.core.search_tasks import SearchConfig
from urts_planning.core.station import StationConfig
from urts_planning.core.tasks import AgentType


def test_a_namespace_list_gives_typed_agents_by_team_at_the_origin_without_depots():
    station = StationConfig(agents=("", "/team_1/uav", "/team_1/biped_2", "/team_2/biped_2"), biped_payload=2)
    roster = station.roster(SearchConfig())
    assert [a.name for a in roster.agents] == ["/team_1/uav", "/team_1/biped_2", "/team_2/biped_2"]
    uav, biped, other = roster.agents
    assert uav.type == AgentType.UAV and uav.speed == station.uav_speed and uav.payload == 0 and uav.team == 1
    assert biped.type == AgentType.BIPED and biped.speed == station.biped_speed and biped.payload == 2
    assert other.team == 2 and np.array_equal(other.position, np.zeros(3))
    assert roster.teams == {1: ["/team_1/uav", "/team_1/biped_2"], 2: ["/team_2/biped_2"]}
    assert roster.depots == {} and roster.search == SearchConfig()
    assert StationConfig().roster(SearchConfig()).agents == ()


def test_a_scenario_gives_its_agents_spawns_depots_and_search_geometry():
    path = default_scenario_path()
    scenario = load_scenario(path)
    roster = StationConfig(scenario_file=path, agents=("/team_9/uav",)).roster(SearchConfig(overlap=0.3))
    assert [a.name for a in roster.agents] == [a.namespace for a in scenario.agents()]
    for agent, spec in zip(roster.agents, scenario.agents()):
        assert np.array_equal(agent.position, [spec.spawn[0], spec.spawn[1], 0.0])
        assert agent.type == (AgentType.UAV if spec.kind == "uav" else AgentType.BIPED)
    for team in scenario.teams:
        assert np.array_equal(roster.depots[team.index], [team.depot[0], team.depot[1], 0.0])
    assert roster.search == SearchConfig(overlap=0.3).with_scenario(scenario)


def test_the_scenario_replaces_the_altitude_camera_and_biped_sensor_radius():
    scenario = load_scenario(default_scenario_path())
    team = scenario.teams[-1]
    search = SearchConfig(overlap=0.3).with_scenario(scenario)
    assert search.uav_altitude == team.uav.flight_altitude
    assert search.uav_fov_deg == 2.0 * team.uav.sensor.half_angle_deg
    sensor = team.bipeds[-1].sensor
    assert np.isclose(search.biped_sensor_range, sensor.range * np.sin(np.radians(sensor.fov_deg) / 2.0))
    assert search.overlap == 0.3  # what the scenario does not say stays


def test_no_flight_altitude_keeps_the_search_altitude_and_a_wide_sensor_counts_as_180_deg():
    from types import SimpleNamespace

    uav = SimpleNamespace(flight_altitude=0.0, sensor=SimpleNamespace(half_angle_deg=40.0))
    biped = SimpleNamespace(sensor=SimpleNamespace(range=2.5, fov_deg=270.0))
    scenario = SimpleNamespace(teams=[SimpleNamespace(uav=uav, bipeds=[biped])])
    search = SearchConfig(uav_altitude=12.0).with_scenario(scenario)
    assert search.uav_altitude == 12.0 and search.uav_fov_deg == 80.0
    assert np.isclose(search.biped_sensor_range, 2.5)  # sin(90 deg): the strip is the whole range wide
