"""Fault and disturbance injection on one agent's signals (paper eqs. (10)-(11)).

Three targets, each an additive time profile from urts_common.signals on
channels given by index, as in the scenario file:

* ``sensor``: f_2 / d_2 on the measurement vector, y = C x + f_2(t). The
  false-data-injection "cyber-attack" is the ``attack`` profile here.
* ``coupling``: co-channel interference on the command link, added to the
  command the controller sent.
* ``actuator``: f_1, added to the input at the actuator, u + f_1(t).

Order on the command path: command + coupling + actuator, then the
actuator limits (the motors cannot exceed them whatever corrupts the
command). Ground-truth odometry is never faulted.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from urts_common.signals import make_profile

TARGETS = ("sensor", "actuator", "coupling")


@dataclass(frozen=True)
class ChannelFault:
    """One profile added to some channels (indices) of one target."""

    target: str
    channels: tuple[int, ...]
    profile: dict


class _AdditiveChannels:
    """Sum of scalar profiles, each added to a fixed set of vector indices."""

    def __init__(self, names: Sequence[str], faults: Sequence[ChannelFault], what: str):
        self._terms = []
        for fault in faults:
            bad = [c for c in fault.channels if not 0 <= c < len(names)]
            if bad:
                listing = ", ".join(f"{i}={n}" for i, n in enumerate(names))
                raise ValueError(f"{what} fault: channel {bad[0]} out of range ({listing})")
            self._terms.append((list(fault.channels), make_profile(fault.profile)))
        self.size = len(names)

    def offset(self, t: float) -> np.ndarray:
        out = np.zeros(self.size)
        for indices, profile in self._terms:
            out[indices] += profile(t)
        return out

    def __bool__(self) -> bool:
        return bool(self._terms)


class AgentFaults:
    """The sensor, coupling and actuator faults of one agent."""

    def __init__(
        self, measurement_names: Sequence[str], command_names: Sequence[str], faults: Sequence[ChannelFault] = ()
    ):
        for fault in faults:
            if fault.target not in TARGETS:
                raise ValueError(f"fault target {fault.target!r} unknown (expected one of {', '.join(TARGETS)})")
        self._sensor = _AdditiveChannels(measurement_names, [f for f in faults if f.target == "sensor"], "sensor")
        self._command = _AdditiveChannels(command_names, [f for f in faults if f.target != "sensor"], "command")

    def measurement(self, t: float, true_value: np.ndarray) -> np.ndarray:
        """y(t) = true value + f_2(t)."""
        return np.asarray(true_value, dtype=float) + self._sensor.offset(t)

    def command(self, t: float, command: np.ndarray) -> np.ndarray:
        """The input reaching the actuator limits: u + d_coupling(t) + f_1(t)."""
        return np.asarray(command, dtype=float) + self._command.offset(t)

    @property
    def affects_commands(self) -> bool:
        """False when the command path is clean (lets the sim skip per-step evaluation)."""
        return bool(self._command)
