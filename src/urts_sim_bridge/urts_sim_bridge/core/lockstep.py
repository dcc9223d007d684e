"""Lockstep bookkeeping between the sim and the controllers (no clock of its own).

Period k starts when the measurements stamped t_k = k * control_period are
published (:meth:`Lockstep.open`). Each controller answers with a command
stamped t_k. The sim may step once every agent has answered for t_k, or
once the wall-clock watchdog has expired; then the agents that did not
answer are counted as missing one step (their last command is held by the
world). Stamps are integer nanoseconds so equality is exact.

An agent taken out of the run (a scenario's ``disable`` fault) is retired:
from then on no period waits for it and it misses none.

The first period (t_0) may wait longer, ``startup_timeout_s``: controllers
synthesise their gains at start-up, and a run whose first seconds are
watchdog steps with no controller (bipeds collapsing under zero torque)
would depend on how fast the machine is.

An agent one of whose nodes is starting again (a respawn after a crash, :meth:`Lockstep.restart`) gets the
same start-up timeout: the periods it is missing from wait for it that long, until it answers one after a new
node of it has subscribed (:meth:`Lockstep.rejoined`) or misses one even so. With the watchdog alone, a
respawned controller or motion planner that took longer than the watchdog to start (5 s under load) cost a
held command mid-stride.

A node that subscribes to an agent's lockstep streams may have missed the period in progress (a respawned
controller or motion planner, or one that joins at the start): until the agent answers, the period is published
again every ``REPUBLISH_PERIOD_S`` for it (:meth:`Lockstep.republish_due`), at t_0 for every agent missing.

Wall time is passed in by the caller, so this class is deterministic and
testable without sleeping.
"""

from __future__ import annotations

from collections.abc import Iterable

#: Wall s between the publications of a period waiting for a starting or rejoining agent (t_0 for every controller,
#: a later period for a respawned controller or motion planner).
REPUBLISH_PERIOD_S = 0.5


class Lockstep:
    def __init__(
        self, agents: Iterable[str], control_period_ns: int, watchdog_s: float, startup_timeout_s: float | None = None
    ):
        if control_period_ns <= 0 or watchdog_s <= 0:
            raise ValueError("control period and watchdog must be positive")
        if startup_timeout_s is not None and startup_timeout_s < watchdog_s:
            raise ValueError("the start-up timeout must be at least the watchdog")
        self.startup_timeout_s = startup_timeout_s
        self.agents = tuple(agents)
        #: The agents each period waits for: every agent until it is retired.
        self.awaited = self.agents
        self.control_period_ns = int(control_period_ns)
        self.watchdog_s = float(watchdog_s)
        self.step = 0
        self.misses: dict[str, int] = {a: 0 for a in self.agents}
        #: Wall seconds from each period's open to each agent's answer, summed over the answered periods after
        #: t_0 (whose wait is the controllers' start-up), and how many periods that sums.
        self.answer_wait_s: dict[str, float] = {a: 0.0 for a in self.agents}
        self.answers_timed: dict[str, int] = {a: 0 for a in self.agents}
        self._answered: set = set()
        self._opened_at: float | None = None
        #: Agents a node of which is starting again: the periods wait for them up to the start-up timeout.
        self.restarting: set = set()
        self._rejoined: set = set()
        #: Agents whose lockstep streams got a new subscriber and which have not answered a period since.
        self.rejoining: set = set()
        self._published_at: float | None = None

    @classmethod
    def for_physics(cls, agents: Iterable[str], physics, startup_timeout_s: float) -> Lockstep:
        """The lockstep of a scenario's ``physics`` (urts_common.scenario): its control period and watchdog, and a
        start-up timeout of at least the watchdog."""
        period_ns = int(round(physics.control_period * 1e9))
        return cls(agents, period_ns, physics.watchdog_s, max(startup_timeout_s, physics.watchdog_s))

    @property
    def stamp_ns(self) -> int:
        """t_k of the period in progress, ns."""
        return self.step * self.control_period_ns

    @property
    def is_open(self) -> bool:
        return self._opened_at is not None

    def open(self, wall_now: float) -> int:
        """The measurements for t_k are out: start waiting (and the watchdog). Returns t_k in ns."""
        self._opened_at = self._published_at = wall_now
        self._answered.clear()
        return self.stamp_ns

    def answer(self, agent: str, stamp_ns: int, wall_now: float | None = None) -> bool:
        """Record a command; True only for a known agent answering the pending t_k. With ``wall_now``, its wait
        since the open is added to :attr:`answer_wait_s` (the first answer per period, t_0 excluded)."""
        if not self.is_open or agent not in self.awaited or stamp_ns != self.stamp_ns:
            return False
        if wall_now is not None and self.step > 0 and agent not in self._answered:
            self.answer_wait_s[agent] += wall_now - self._opened_at
            self.answers_timed[agent] += 1
        self._answered.add(agent)
        return True

    def mean_answer_wait_s(self, agent: str) -> float:
        """Mean wall seconds ``agent`` took to answer a period (0 before any timed answer)."""
        n = self.answers_timed[agent]
        return self.answer_wait_s[agent] / n if n else 0.0

    def retire(self, agent: str) -> None:
        """No period waits for ``agent`` from now on (it is out of the run); its misses so far stay counted."""
        self.awaited = tuple(a for a in self.awaited if a != agent)
        self._answered.discard(agent)
        self.restarting.discard(agent)
        self._rejoined.discard(agent)
        self.rejoining.discard(agent)

    def _publish_missed_periods_again(self, agent: str) -> bool:
        """From now on the periods ``agent`` misses are published again for it; False (and nothing changed) when
        no period waits for it."""
        if agent not in self.awaited:
            return False
        self.rejoining.add(agent)
        return True

    def restart(self, agent: str) -> None:
        """A node of ``agent`` is starting again: wait for it as for a starting one until it is back, and publish
        the periods it misses again for it."""
        if self._publish_missed_periods_again(agent) and self.startup_timeout_s is not None:
            self.restarting.add(agent)
            self._rejoined.discard(agent)

    def rejoined(self, agent: str) -> None:
        """A new node of ``agent`` has subscribed to its streams: the periods it misses are published again for it,
        and its next answer ends its restart."""
        if self._publish_missed_periods_again(agent) and agent in self.restarting:
            self._rejoined.add(agent)

    def answered(self, agent: str) -> bool:
        return agent in self._answered

    @property
    def complete(self) -> bool:
        return len(self._answered) == len(self.awaited)

    @property
    def starting(self) -> bool:
        """Waiting for the first answer set (t_0), under the start-up timeout."""
        return self.step == 0 and self.startup_timeout_s is not None

    def missing(self) -> tuple[str, ...]:
        return tuple(a for a in self.awaited if a not in self._answered)

    def expired(self, wall_now: float) -> bool:
        waiting_for_a_start = self.starting or not self.restarting.isdisjoint(self.missing())
        limit = self.startup_timeout_s if waiting_for_a_start else self.watchdog_s
        return self.is_open and wall_now - self._opened_at >= limit

    def ready(self, wall_now: float) -> bool:
        """May the sim step now?"""
        return self.is_open and (self.complete or self.expired(wall_now))

    def republish_due(self, wall_now: float) -> tuple[str, ...]:
        """The agents the period in progress is due to be published again for (none if it is not due): at t_0 every
        one missing, later the missing ones that are rejoining; each time ``REPUBLISH_PERIOD_S`` after the last
        publication (:meth:`open`, :meth:`published`)."""
        if not self.is_open or wall_now - self._published_at < REPUBLISH_PERIOD_S:
            return ()
        missing = self.missing()
        return missing if self.starting else tuple(sorted(self.rejoining.intersection(missing)))

    def published(self, wall_now: float) -> None:
        """The period in progress has been published again."""
        self._published_at = wall_now

    def advance(self) -> tuple[str, ...]:
        """Close period k (the sim has stepped); count and return the agents that missed it."""
        if not self.is_open:
            raise RuntimeError("advance() without open(): publish the measurements first")
        missed = self.missing()
        for agent in missed:
            self.misses[agent] += 1
        back = {a for a in self._rejoined if a in self._answered}
        self.restarting.difference_update(back | set(missed))
        self._rejoined.difference_update(back | set(missed))
        self.rejoining.intersection_update(missed)  # an answer ends the rejoin (t_0's: the start-up's)
        self.step += 1
        self._opened_at = None
        self._answered.clear()
        return missed

    @property
    def total_misses(self) -> int:
        return sum(self.misses.values())
