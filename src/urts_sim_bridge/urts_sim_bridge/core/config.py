"""The sim bridge's parameters, declared by its node from this dataclass (urts_common.parameters)."""

from __future__ import annotations

from dataclasses import dataclass

from urts_common.parameters import parameter


@dataclass(frozen=True)
class BridgeConfig:
    """What the sim bridge runs and how it keeps time with the controllers.

    Attributes
    ----------
    scenario_file : str
        The scenario to simulate; empty for the built-in default.
    lockstep : bool
        Whether each control period waits for every agent's command (core.lockstep).
    startup_timeout : float
        Wall s the first period may wait for the controllers (at least the scenario's watchdog).
    paused : bool
        Hold the world before its next physics step; the only parameter that may change while the bridge runs.
    """

    scenario_file: str = parameter("", "Scenario YAML to simulate; empty = the built-in default")
    lockstep: bool = parameter(
        False, "Wait each control period for every agent's command (true) or free-run with held commands (false)"
    )
    startup_timeout: float = parameter(
        300.0, "Wall s the first period (t_0) waits for every controller's first command before the watchdog applies"
    )
    paused: bool = parameter(False, "Hold the world before its next physics step while true", dynamic=True)
