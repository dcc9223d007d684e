"""How often the sim bridge publishes what it does not publish every control period.

Sim-time streams are due on whole control periods (:class:`Schedule`); the status on /diagnostics and the free
run's executor passes are wall-time ones (:class:`RealTimeFactor`, :class:`Throttle`). Wall time is passed in by the
caller, so these are deterministic and testable without sleeping.
"""

from __future__ import annotations

from urts_common.periods import periods_in

#: Sim s between footprint observations for /coverage (a UAV at 3 m/s moves 0.75 m of its 5.8 m wide footprint)
COVERAGE_OBSERVE_PERIOD_S = 0.25
#: Sim s between /coverage grids (40 kB for the default 20 m x 20 m map at 0.1 m)
COVERAGE_PUBLISH_PERIOD_S = 1.0
#: Sim s between /clock messages (20 Hz, as Gazebo's gazebo_ros_init publishes it at a chosen rate rather than every
#: step): no node needs a finer clock -- the controllers and the bipeds' motion planners run on the stamps of the
#: lockstep streams, the finest sim-time timer is the behaviour layer's 0.05 s tick -- and every /clock message
#: wakes every process of the mission (docs/BENCHMARKS.md, "Session 16").
CLOCK_PERIOD_S = 0.05
#: Sim s between /tf messages (20 Hz, robot_state_publisher's default rate: a viewer interpolates, tf2 looks
#: transforms up between messages; the 29 moving frames of the default mission are the largest stream but the map)
TF_PERIOD_S = 0.05
#: Wall s between the lockstep status messages on /diagnostics
DIAGNOSTICS_PERIOD_S = 1.0
#: Free-running, commands and housekeeping (parameters, own clock) are served at most this often
#: (wall s): an executor pass costs as much as publishing a whole period.
FREE_RUN_SPIN_PERIOD_S = 0.005


class Schedule:
    """Period k's stamp, and which of the slower streams period k carries.

    Parameters
    ----------
    period_ns : int
        The control period, ns.
    throttled_odom_period_s : float
        Sim s between the messages of each agent's throttled odometry (urts_common.topics).
    """

    def __init__(self, period_ns: int, throttled_odom_period_s: float):
        self.period_ns = int(period_ns)
        self._clock = periods_in(CLOCK_PERIOD_S, period_ns)
        self._tf = periods_in(TF_PERIOD_S, period_ns)
        self._observe = periods_in(COVERAGE_OBSERVE_PERIOD_S, period_ns)
        self._coverage = periods_in(COVERAGE_PUBLISH_PERIOD_S, period_ns)
        self._throttled_odom = periods_in(throttled_odom_period_s, period_ns)

    def stamp_ns(self, k: int) -> int:
        """t_k, ns."""
        return k * self.period_ns

    def clock(self, k: int) -> bool:
        return k % self._clock == 0

    def tf(self, k: int) -> bool:
        return k % self._tf == 0

    def throttled_odom(self, k: int) -> bool:
        return k % self._throttled_odom == 0

    def observe_coverage(self, k: int) -> bool:
        """Whether the footprints of t_k are added to the area seen."""
        return k % self._observe == 0

    def publish_coverage(self, k: int) -> bool:
        """Whether the area seen is published at t_k (a period that observes it)."""
        return self.observe_coverage(k) and k % self._coverage == 0


class Throttle:
    """Due once ``period_s`` wall s have passed since the last :meth:`mark`."""

    def __init__(self, period_s: float, wall_now: float = 0.0):
        self.period_s = float(period_s)
        self._last = wall_now

    def due(self, wall_now: float) -> bool:
        return wall_now - self._last >= self.period_s

    def mark(self, wall_now: float) -> None:
        self._last = wall_now


class RealTimeFactor:
    """Sim s per wall s since the last reading, read at most every ``DIAGNOSTICS_PERIOD_S`` of wall time."""

    def __init__(self, wall_now: float, sim_now: float = 0.0):
        self._wall, self._sim = wall_now, sim_now

    def read(self, wall_now: float, sim_now: float) -> float | None:
        """The factor since the last reading, or None before ``DIAGNOSTICS_PERIOD_S`` has passed."""
        elapsed = wall_now - self._wall
        if elapsed < DIAGNOSTICS_PERIOD_S:
            return None
        rtf = (sim_now - self._sim) / elapsed
        self._wall, self._sim = wall_now, sim_now
        return rtf
