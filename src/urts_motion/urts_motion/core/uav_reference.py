"""The UAV's reference over time: Fig. 2's UAV behaviours as flying references, and the rolling window of it.

A behaviour becomes a reference (core.flight) that starts where the UAV is when the behaviour arrives: fly
the segment, climb or descend in place at the current heading, hover at the end of the reference it was
following, or turn once all the way round (a look-around). LANDED and the exceptions get none: the
controller holds. The motion planner node streams :meth:`UavReference.window` of it every
``publish_period``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from urts_common.frames import nearest_branch
from urts_common.parameters import parameter

from .flight import FlightParams, FlightReference, plan_flight, turn_in_place

#: Behaviour kinds (urts_interfaces BehaviorState constants, translated by the node).
FLY, VERTICAL, HOVER, LOOK_AROUND = "fly", "vertical", "hover", "look_around"
#: A look-around turns once all the way round.
LOOK_AROUND_TURN = 2.0 * np.pi


@dataclass(frozen=True)
class UavReferenceParams:
    """How the UAV's behaviours become references; the flight limits' defaults are FlightParams'."""

    #: The UAV's motion planner is not in the lockstep: while planning keeps its executor busy (a long flight
    #: takes about 0.3 s wall to plan, more under load) the sim and the controller run on, and a window shorter
    #: than that lag runs dry and stops the UAV abruptly (seen: a UAV at 2 m/s crashed). A UAV window is small
    #: (20 ms samples, 4 DOF).
    window: float = parameter(4.0, "Seconds of reference per published message (a rolling window)")
    #: A window holds 4 s of reference, and each new behaviour's is published at once (the node), so the period only
    #: refreshes it: at 0.1 s, 40 copies of every sample were built, sent and parsed (a fifth of the composed UAV
    #: process's CPU, docs/decisions.md "One /clock subscription per process").
    publish_period: float = parameter(0.5, "Period of the reference window, sim s (a new behaviour's is sent at once)")
    max_speed: float = parameter(FlightParams.max_speed, "Flight speed limit, m/s")
    max_acceleration: float = parameter(FlightParams.max_acceleration, "Bound on |r''|, m/s^2")
    max_yaw_rate: float = parameter(FlightParams.max_yaw_rate, "Yaw-rate limit (heading mode, look-around), rad/s")
    yaw_mode: str = parameter(
        "fixed",
        "Yaw while flying: fixed (hold the heading at the "
        "segment start: a downward camera does not need to "
        "face the way) | heading (face the path tangent)",
    )

    def __post_init__(self):
        if self.yaw_mode not in ("fixed", "heading"):
            raise ValueError(f"yaw_mode: {self.yaw_mode!r} is not fixed or heading")

    @property
    def flight(self) -> FlightParams:
        return FlightParams(
            max_speed=self.max_speed,
            max_acceleration=self.max_acceleration,
            max_yaw_rate=self.max_yaw_rate,
            yaw_mode=self.yaw_mode,
        )


@dataclass(frozen=True)
class UavWindow:
    """Samples of the reference, times absolute (sim s)."""

    t: np.ndarray
    position: np.ndarray
    yaw: np.ndarray
    velocity: np.ndarray
    yaw_rate: np.ndarray
    acceleration: np.ndarray
    yaw_acceleration: np.ndarray


class UavReference:
    """The reference the UAV follows, planned behaviour by behaviour."""

    def __init__(self, params: UavReferenceParams = UavReferenceParams()):
        self.params = params
        self.plan: FlightReference | None = None  # times from t0
        self.t0 = 0.0

    def pose(self, position, yaw: float):
        """(position, yaw) measured, the yaw unwrapped to the branch of the reference it follows.

        The controller integrates the yaw error (eq. (9)) against an unwrapped yaw, so a reference that jumped
        by 2 pi after a look-around would wind that integral up.
        """
        if self.plan is not None:
            yaw = float(nearest_branch(yaw, self.plan.yaw[-1]))
        return np.asarray(position, float), yaw

    def _held_point(self, position, yaw: float):
        """Where a UAV hovers: the end of the reference it was following, else where it is."""
        if self.plan is not None:
            return self.plan.position[-1], float(self.plan.yaw[-1])
        return self.pose(position, yaw)

    def behave(self, kind: str | None, points: np.ndarray, position, yaw: float, now: float) -> bool:
        """Plan the reference of a behaviour of ``kind`` (None: none, the controller holds) along ``points``
        (N, 3), from the UAV at ``position`` and ``yaw``, starting at ``now``; whether a reference was planned.
        Raises what core.flight raises (RuntimeError, ValueError) for a segment it cannot fly."""
        flight = self.params.flight
        if kind == FLY and len(points):
            start, yaw = self.pose(position, yaw)
            if flight.yaw_mode == "fixed":
                flight = replace(flight, fixed_yaw=yaw)
            plan = plan_flight(np.vstack([start, points]), flight, start_yaw=yaw)
        elif kind == VERTICAL and len(points):
            start, yaw = self.pose(position, yaw)
            plan = plan_flight(np.vstack([start, points[-1]]), replace(flight, yaw_mode="fixed", fixed_yaw=yaw))
        elif kind == HOVER:
            plan = turn_in_place(*self._held_point(position, yaw), 0.0, flight)
        elif kind == LOOK_AROUND:
            plan = turn_in_place(*self._held_point(position, yaw), LOOK_AROUND_TURN, flight)
        else:
            return False
        self.plan, self.t0 = plan, now
        return True

    def window(self, now: float) -> UavWindow | None:
        """The next ``window`` seconds of the reference from ``now`` (its last sample once it has ended)."""
        if self.plan is None:
            return None
        ref = self.plan
        t = ref.t + self.t0
        k0 = int(np.clip(np.searchsorted(t, now), 0, len(t) - 1))
        k = slice(k0, min(len(t), k0 + int(np.ceil(self.params.window / self.params.flight.dt)) + 1))
        return UavWindow(
            t[k],
            ref.position[k],
            ref.yaw[k],
            ref.velocity[k],
            ref.yaw_rate[k],
            ref.acceleration[k],
            ref.yaw_acceleration[k],
        )
