"""The other bipeds a path planner keeps its separation from (Section II.B), and which of them it yields to.

Only the biped of lower priority yields, so that two agents never swerve into each other: priority goes to the
smaller namespace. Each peer is predicted at constant velocity from its last odometry (core.replanning).
"""

from __future__ import annotations

from dataclasses import dataclass

from urts_common.parameters import names_field, parameter
from urts_common.scenario import load_scenario

from .replanning import AgentPrediction


@dataclass(frozen=True)
class PeerConfig:
    """Where a path planner's peers come from; the documented fields are the path_planner node's parameters."""

    scenario_file: str = parameter(
        "",
        "Scenario YAML; the other bipeds' namespaces and the planner's seed come from it "
        "(empty: use 'other_agents' and the 'seed' parameter)",
    )
    other_agents: tuple[str, ...] = names_field(
        "Namespaces of the other bipeds to keep separation from, when no scenario is given"
    )

    def names(self, me: str) -> list[str]:
        """The other bipeds' namespaces: the scenario's bipeds, or ``other_agents``, without ``me``.

        Parameters
        ----------
        me : str
            This planner's namespace.
        """
        if self.scenario_file:
            names = [a.namespace for a in load_scenario(self.scenario_file).agents() if a.kind == "biped"]
        else:
            names = [a for a in self.other_agents if a]
        return [n for n in names if n != me]


class Peers:
    """The other bipeds as last heard from, and the ones ``me`` yields to.

    Parameters
    ----------
    me : str
        This planner's namespace.
    stale_after : float
        Sim seconds after which a peer's odometry is too old to extrapolate.
    """

    def __init__(self, me: str, stale_after: float):
        self.me = me
        self.stale_after = stale_after
        self.heard: dict[str, tuple[float, AgentPrediction]] = {}  # name -> (sim time received, prediction)

    def hear(self, name: str, stamp: float, position, velocity) -> None:
        """Record a peer's odometry: its planar ``position`` and ``velocity``, received at sim time ``stamp``."""
        self.heard[name] = (stamp, AgentPrediction(name, tuple(position[:2]), tuple(velocity[:2])))

    def yield_to(self, now: float) -> list[AgentPrediction]:
        """The peers of higher priority (smaller namespaces: they keep their paths), as predicted at ``now``.

        A peer not heard from for ``stale_after`` is predicted where it was last seen, standing still, rather
        than sweeping on with an old velocity.
        """
        return [
            a if now - seen <= self.stale_after else AgentPrediction(a.name, a.position)
            for name, (seen, a) in self.heard.items()
            if name < self.me
        ]
