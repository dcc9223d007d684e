"""Lockstep bookkeeping: one period per full answer set, misses counted on watchdog expiry, periods published again
for starting and rejoining agents."""

from types import SimpleNamespace

import pytest

from urts_sim_bridge.core.lockstep import REPUBLISH_PERIOD_S, Lockstep

PERIOD_NS = 10_000_000
AGENTS = ("/team_1/uav", "/team_1/biped_2")


def test_full_answer_set_advances_exactly_one_period():
    ls = Lockstep(AGENTS, PERIOD_NS, watchdog_s=0.5)
    for k in range(3):
        assert ls.open(wall_now=float(k)) == k * PERIOD_NS
        assert ls.answer(AGENTS[0], k * PERIOD_NS)
        assert not ls.ready(wall_now=float(k))  # one answer is not enough
        assert ls.answer(AGENTS[1], k * PERIOD_NS)
        assert ls.ready(wall_now=float(k))
        assert ls.advance() == ()
        assert ls.stamp_ns == (k + 1) * PERIOD_NS
    assert ls.total_misses == 0


def test_watchdog_expiry_counts_the_missing_agent_only():
    ls = Lockstep(AGENTS, PERIOD_NS, watchdog_s=0.5)
    ls.open(wall_now=100.0)
    ls.answer(AGENTS[0], 0)
    assert not ls.ready(wall_now=100.49)
    assert ls.ready(wall_now=100.5)
    assert ls.advance() == (AGENTS[1],)
    assert ls.misses == {AGENTS[0]: 0, AGENTS[1]: 1}
    ls.open(wall_now=101.0)
    assert ls.ready(wall_now=101.6)
    assert ls.advance() == AGENTS
    assert ls.misses == {AGENTS[0]: 1, AGENTS[1]: 2}
    assert ls.step == 2


def test_stale_unknown_and_early_answers_are_rejected():
    ls = Lockstep(AGENTS, PERIOD_NS, watchdog_s=0.5)
    assert not ls.answer(AGENTS[0], 0)  # nothing published yet
    ls.open(wall_now=0.0)
    ls.answer(AGENTS[0], 0)
    ls.answer(AGENTS[1], 0)
    ls.advance()
    ls.open(wall_now=1.0)
    assert not ls.answer(AGENTS[0], 0)  # answers t_0, pending is t_1
    assert not ls.answer("/team_9/uav", PERIOD_NS)
    assert not ls.answered(AGENTS[0])
    assert ls.answer(AGENTS[0], PERIOD_NS) and ls.answered(AGENTS[0])


def test_duplicate_answers_do_not_complete_the_set():
    ls = Lockstep(AGENTS, PERIOD_NS, watchdog_s=0.5)
    ls.open(wall_now=0.0)
    ls.answer(AGENTS[0], 0)
    ls.answer(AGENTS[0], 0)
    assert not ls.complete


def test_advance_without_open_is_an_error():
    with pytest.raises(RuntimeError):
        Lockstep(AGENTS, PERIOD_NS, 0.5).advance()


def test_first_period_waits_for_the_start_up_timeout_then_the_watchdog_applies():
    ls = Lockstep(AGENTS, PERIOD_NS, watchdog_s=0.5, startup_timeout_s=60.0)
    ls.open(0.0)
    assert ls.starting and not ls.ready(59.9) and ls.ready(60.0)  # controllers still synthesising their gains
    assert ls.advance() == tuple(AGENTS)
    ls.open(100.0)
    assert not ls.starting and ls.ready(100.5)
    with pytest.raises(ValueError):
        Lockstep(AGENTS, PERIOD_NS, watchdog_s=0.5, startup_timeout_s=0.1)


def test_answer_waits_are_timed_after_the_first_period_once_per_agent():
    ls = Lockstep(AGENTS, PERIOD_NS, watchdog_s=0.5)
    ls.open(wall_now=0.0)
    ls.answer(AGENTS[0], 0, wall_now=30.0)  # t_0: the controllers' start-up, not a period's wait
    ls.answer(AGENTS[1], 0, wall_now=30.0)
    ls.advance()
    for k, (wait_uav, wait_biped) in enumerate([(0.002, 0.004), (0.004, 0.008)], start=1):
        ls.open(wall_now=float(k))
        assert ls.answer(AGENTS[0], k * PERIOD_NS, wall_now=k + wait_uav)
        ls.answer(AGENTS[0], k * PERIOD_NS, wall_now=k + 0.4)  # a repeated answer is not a second wait
        ls.answer(AGENTS[1], k * PERIOD_NS, wall_now=k + wait_biped)
        ls.advance()
    assert ls.mean_answer_wait_s(AGENTS[0]) == pytest.approx(0.003)
    assert ls.mean_answer_wait_s(AGENTS[1]) == pytest.approx(0.006)
    assert ls.answers_timed == {AGENTS[0]: 2, AGENTS[1]: 2}


def test_a_retired_agent_is_no_longer_waited_for_and_misses_nothing():
    ls = Lockstep(AGENTS, PERIOD_NS, watchdog_s=0.5)
    ls.open(wall_now=0.0)
    ls.answer(AGENTS[0], 0)
    assert ls.advance() == (AGENTS[1],)  # the watchdog closed t_0 without it
    ls.retire(AGENTS[1])
    ls.open(wall_now=1.0)
    assert not ls.answer(AGENTS[1], PERIOD_NS)  # a late command of the retired agent is not an answer
    assert ls.missing() == (AGENTS[0],) and not ls.ready(wall_now=1.0)
    assert ls.answer(AGENTS[0], PERIOD_NS) and ls.ready(wall_now=1.0)  # at once, no watchdog
    assert ls.advance() == ()
    assert ls.misses == {AGENTS[0]: 0, AGENTS[1]: 1}  # the miss before it was retired stays


def full_period(ls, wall, agents=AGENTS):
    ls.open(wall_now=wall)
    for agent in agents:
        ls.answer(agent, ls.stamp_ns)
    assert ls.ready(wall_now=wall)
    return ls.advance()


def test_a_restarting_agent_is_waited_for_as_at_the_start_until_it_answers_after_rejoining():
    ls = Lockstep(AGENTS, PERIOD_NS, watchdog_s=0.5, startup_timeout_s=30.0)
    full_period(ls, 0.0)
    biped = AGENTS[1]
    ls.restart(biped)  # its motion planner died: its controller still answers from the reference it has
    assert full_period(ls, 1.0) == () and biped in ls.restarting
    ls.open(wall_now=2.0)
    ls.answer(AGENTS[0], ls.stamp_ns)
    assert not ls.ready(wall_now=2.0 + 25.0)  # far past the watchdog: the new node is still starting
    ls.rejoined(biped)  # it subscribed; its answer comes
    ls.answer(biped, ls.stamp_ns)
    assert ls.ready(wall_now=28.0) and ls.advance() == () and not ls.restarting
    ls.open(wall_now=30.0)
    ls.answer(AGENTS[0], ls.stamp_ns)
    assert ls.ready(wall_now=30.5) and ls.advance() == (biped,)  # back to the watchdog


def waiting_after_a_restart_notice():
    """A lockstep whose second period, opened at wall 1 s after a restart notice for AGENTS[1], has AGENTS[0]'s
    answer only."""
    ls = Lockstep(AGENTS, PERIOD_NS, watchdog_s=0.5, startup_timeout_s=30.0)
    full_period(ls, 0.0)
    ls.restart(AGENTS[1])
    ls.open(wall_now=1.0)
    ls.answer(AGENTS[0], ls.stamp_ns)
    return ls


def test_a_restart_that_never_comes_back_costs_one_long_wait():
    ls = waiting_after_a_restart_notice()
    assert not ls.ready(wall_now=30.9) and ls.ready(wall_now=31.0)
    assert ls.advance() == (AGENTS[1],) and not ls.restarting
    ls.open(wall_now=32.0)
    ls.answer(AGENTS[0], ls.stamp_ns)
    assert ls.ready(wall_now=32.5)


def test_a_restart_is_ignored_without_a_start_up_timeout_or_for_a_retired_agent():
    ls = Lockstep(AGENTS, PERIOD_NS, watchdog_s=0.5)
    ls.restart(AGENTS[1])
    assert not ls.restarting
    ls = Lockstep(AGENTS, PERIOD_NS, watchdog_s=0.5, startup_timeout_s=30.0)
    ls.retire(AGENTS[1])
    ls.restart(AGENTS[1])
    assert not ls.restarting


def test_a_starting_period_is_published_again_for_every_missing_agent_each_republish_period():
    ls = Lockstep(AGENTS, PERIOD_NS, watchdog_s=0.5, startup_timeout_s=30.0)
    ls.open(wall_now=0.0)
    ls.answer(AGENTS[0], 0)
    assert ls.republish_due(REPUBLISH_PERIOD_S - 0.01) == ()
    assert ls.republish_due(REPUBLISH_PERIOD_S) == (AGENTS[1],)
    ls.published(REPUBLISH_PERIOD_S)
    assert ls.republish_due(REPUBLISH_PERIOD_S + 0.1) == ()  # counted from the last publication
    ls.answer(AGENTS[1], 0)
    assert ls.republish_due(10.0) == ()  # nobody missing


def test_a_later_period_is_published_again_only_for_a_missing_agent_that_got_a_new_subscriber():
    ls = Lockstep(AGENTS, PERIOD_NS, watchdog_s=5.0, startup_timeout_s=30.0)
    for agent in AGENTS:
        ls.rejoined(agent)  # the controllers subscribing at start-up
    full_period(ls, 0.0)
    assert not ls.rejoining  # their answers ended it
    ls.open(wall_now=1.0)
    assert ls.republish_due(2.0) == ()  # both missing, neither rejoining: the watchdog alone
    ls.rejoined(AGENTS[1])  # a respawned node of it subscribed
    assert ls.republish_due(2.0) == (AGENTS[1],)
    ls.answer(AGENTS[1], ls.stamp_ns)
    assert ls.republish_due(2.0) == ()
    ls.answer(AGENTS[0], ls.stamp_ns)
    ls.advance()
    assert not ls.rejoining


def test_a_restart_notice_republishes_until_the_agent_answers_and_a_retired_agent_never():
    ls = waiting_after_a_restart_notice()
    assert ls.republish_due(1.0 + REPUBLISH_PERIOD_S) == (AGENTS[1],)
    assert ls.advance() == (AGENTS[1],) and AGENTS[1] in ls.rejoining  # a miss does not end the rejoin
    ls.retire(AGENTS[1])
    ls.rejoined(AGENTS[1])
    ls.restart(AGENTS[1])
    assert not ls.rejoining and not ls.restarting


def test_for_physics_takes_the_scenario_s_period_and_at_least_its_watchdog_at_start_up():
    physics = SimpleNamespace(control_period=0.01, watchdog_s=5.0)
    ls = Lockstep.for_physics(AGENTS, physics, startup_timeout_s=1.0)
    assert ls.control_period_ns == PERIOD_NS and ls.watchdog_s == 5.0 and ls.startup_timeout_s == 5.0
    assert Lockstep.for_physics(AGENTS, physics, startup_timeout_s=300.0).startup_timeout_s == 300.0
