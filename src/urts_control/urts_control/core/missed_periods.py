"""The periods a controller did not answer in time, as its status reports them (ControllerStatus.missed_steps).

Two ways to miss one: a measurement never seen (the sim stepped on, its stamps skip periods), and an answer that
came after the sim's watchdog had closed its period. Wall time is passed in, so this is testable without DDS.
"""

from __future__ import annotations


class MissedPeriods:
    """The count of one controller's missed periods.

    Parameters
    ----------
    period : float
        The control period, s.
    watchdog_s : float
        Wall s the sim waits for an answer before it steps without it (the scenario's watchdog).
    """

    def __init__(self, period: float, watchdog_s: float):
        self.period = float(period)
        self.watchdog_s = float(watchdog_s)
        self.count = 0
        self._last_t: float | None = None

    def answered(self, t: float, waited_ns: int) -> int:
        """An answer to the measurement of t_k (s), ``waited_ns`` wall ns after the sim published it; the count."""
        if self._last_t is not None and t - self._last_t > 1.5 * self.period:
            self.count += int(round((t - self._last_t) / self.period)) - 1  # measurements never seen
        if waited_ns > self.watchdog_s * 1e9:
            self.count += 1  # answered after the sim's watchdog closed t_k
        self._last_t = t
        return self.count
