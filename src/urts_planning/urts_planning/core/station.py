"""The ground station's agents (Section II.A): their types, teams, spawn points, speeds, payloads and the teams'
depots, from the scenario or from a list of namespaces."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from urts_common.parameters import names_field, parameter
from urts_common.scenario import load_scenario
from urts_common.topics import parse_namespace

from .search_tasks import SearchConfig
from .tasks import Agent, AgentType


@dataclass(frozen=True)
class StationConfig:
    """Who the ground station allocates to and how often; the documented fields are the task_allocator node's
    parameters."""

    scenario_file: str = parameter(
        "", "Scenario YAML: agents, spawn points, sensors, flight altitude (empty: use 'agents')"
    )
    agents: tuple[str, ...] = names_field(
        "Agent namespaces when no scenario is given, e.g. /team_1/uav, /team_1/biped_2"
    )
    uav_speed: float = parameter(3.0, "UAV cruise speed for the cost estimate, m/s")
    biped_speed: float = parameter(0.15, "Biped walking speed for the cost estimate, m/s")
    biped_payload: int = parameter(1, "Supply units each biped starts with")
    period: float = parameter(0.25, "Allocation and publishing period, sim s")

    def roster(self, search: SearchConfig) -> Roster:
        """The agents of the scenario, or of ``agents`` (spawned at the origin, no depots).

        Parameters
        ----------
        search : SearchConfig
            The search parameters, whose altitude and sensors a scenario replaces (``SearchConfig.with_scenario``).
        """
        if self.scenario_file:
            scenario = load_scenario(self.scenario_file)
            search = search.with_scenario(scenario)
            depots = {t.index: np.array([t.depot[0], t.depot[1], 0.0]) for t in scenario.teams if t.depot is not None}
            specs = [(a.namespace, a.kind, (a.spawn[0], a.spawn[1], 0.0)) for a in scenario.agents()]
        else:
            depots = {}
            specs = [(name, parse_namespace(name)[2], (0.0, 0.0, 0.0)) for name in self.agents if name]
        return Roster(tuple(self._agent(*spec) for spec in specs), depots, search)

    def _agent(self, name: str, kind: str, position) -> Agent:
        """An agent as first known: a UAV carries no supplies, a biped ``biped_payload``."""
        uav = kind == "uav"
        return Agent(
            name,
            AgentType.UAV if uav else AgentType.BIPED,
            position,
            speed=self.uav_speed if uav else self.biped_speed,
            payload=0 if uav else self.biped_payload,
            team=parse_namespace(name)[0],
        )


@dataclass(frozen=True)
class Roster:
    """The mission's agents, in the scenario's (or the list's) order, with the teams' depots and the search
    parameters that go with them.

    Attributes
    ----------
    agents : tuple of Agent
    depots : dict
        Team number -> (3,) where its bipeds get supplies.
    search : SearchConfig
    """

    agents: tuple[Agent, ...]
    depots: dict[int, np.ndarray]
    search: SearchConfig

    @property
    def teams(self) -> dict[int, list[str]]:
        """Team number -> its agents' namespaces."""
        teams: dict[int, list[str]] = {}
        for agent in self.agents:
            teams.setdefault(agent.team, []).append(agent.name)
        return teams
