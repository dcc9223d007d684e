"""The initial search tasks of a mission: one route per agent over its team's area (Section II)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from urts_common.parameters import parameter

from .coverage import biped_route, lawnmower
from .occupancy import OccupancyGridMap
from .partition import Region, partition_teams, split_equal_free
from .tasks import AgentType, Task, TaskType
from .validity import GridValidity


@dataclass(frozen=True)
class SearchConfig:
    """The search routes' geometry; the documented fields are the ground station's parameters (a scenario's
    flight altitude and sensors replace the first three)."""

    uav_altitude: float = parameter(10.0, "Search altitude, m")
    uav_fov_deg: float = parameter(60.0, "Downward camera full field of view, deg")
    biped_sensor_range: float = parameter(2.0, "Effective biped sensor radius, m")
    overlap: float = parameter(0.2, "Fraction of a footprint shared by neighbouring lanes")
    robot_radius: float = parameter(0.25, "Biped footprint radius for the free routes, m")
    priority: float = 1.0

    @property
    def uav_fov(self) -> float:
        """rad"""
        return float(np.radians(self.uav_fov_deg))

    def with_scenario(self, scenario) -> SearchConfig:
        """These values with a scenario's (urts_common.scenario.Scenario) flight altitude, UAV camera and biped
        sensors; the last team's and the last biped's where there are several.

        The UAV's full field of view is twice its camera's half-angle; its altitude stays when the scenario gives
        none. A biped's effective radius is R = range * sin(fov / 2), fov at most 180 deg: the half-width of the
        strip that its forward cone sweeps along a lane (docs/planning.md, "Search tasks").
        """
        config = self
        for team in scenario.teams:
            uav = team.uav
            config = replace(
                config,
                uav_altitude=uav.flight_altitude or config.uav_altitude,
                uav_fov_deg=2.0 * uav.sensor.half_angle_deg,
            )
            for biped in team.bipeds:
                half = np.radians(min(biped.sensor.fov_deg, 180.0)) / 2.0
                config = replace(config, biped_sensor_range=biped.sensor.range * np.sin(half))
        return config


@dataclass(frozen=True)
class TeamPlan:
    team: int
    area: Region
    sub_regions: tuple  # one per biped, in the order of the biped names


def plan_teams(grid: OccupancyGridMap, bipeds_per_team: dict[int, int]) -> list[TeamPlan]:
    """Team areas (equal free area), each cut into one sub-region per biped."""
    teams = sorted(bipeds_per_team)
    areas = partition_teams(grid, len(teams))
    plans = []
    for team, area in zip(teams, areas):
        axis = 1 if area.width >= area.height else 0  # strips along the long side
        subs = split_equal_free(grid, area, max(bipeds_per_team[team], 1), axis) if bipeds_per_team[team] else []
        plans.append(TeamPlan(team, area, tuple(subs)))
    return plans


def make_search_tasks(
    grid: OccupancyGridMap,
    team_agents: dict[int, Sequence[str]],
    config: SearchConfig = SearchConfig(),
    validity: GridValidity = None,
) -> list[Task]:
    """One SEARCH task per agent: the UAV's lawnmower over the team area, each biped's route over its strip.

    ``team_agents`` maps a team number to its agents' namespaces; an agent
    whose name ends in ``/uav`` is the UAV. Task ids are
    ``search_<team>_<agent>``; the intended agent is only a hint (the
    optimiser decides), so the task records the team and required type.
    """
    validity = validity or GridValidity(grid, config.robot_radius)
    bipeds = {team: [a for a in agents if not a.endswith("/uav")] for team, agents in team_agents.items()}
    tasks = []
    for plan in plan_teams(grid, {team: len(b) for team, b in bipeds.items()}):
        for name in team_agents[plan.team]:
            if name.endswith("/uav"):
                tasks.append(
                    Task(
                        f"search_{plan.team}_uav",
                        TaskType.SEARCH,
                        waypoints=lawnmower(plan.area, config.uav_altitude, config.uav_fov, config.overlap),
                        priority=config.priority,
                        required_type=AgentType.UAV,
                        team=plan.team,
                    )
                )
        for name, sub in zip(bipeds[plan.team], plan.sub_regions):
            route = biped_route(validity, sub, config.biped_sensor_range, config.overlap)
            if len(route):
                tasks.append(
                    Task(
                        f"search_{plan.team}_{name.rsplit('/', 1)[-1]}",
                        TaskType.SEARCH,
                        waypoints=route,
                        priority=config.priority,
                        required_type=AgentType.BIPED,
                        team=plan.team,
                    )
                )
    return tasks
