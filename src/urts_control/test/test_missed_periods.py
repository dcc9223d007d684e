"""The periods a controller did not answer in time (core.missed_periods): skipped stamps and late answers."""

from urts_control.core.missed_periods import MissedPeriods

PERIOD, WATCHDOG = 0.01, 0.5


def test_answers_in_time_to_every_period_miss_none():
    missed = MissedPeriods(PERIOD, WATCHDOG)
    assert [missed.answered(k * PERIOD, 1_000_000) for k in range(5)] == [0] * 5


def test_measurements_never_seen_count_once_each():
    missed = MissedPeriods(PERIOD, WATCHDOG)
    missed.answered(0.0, 0)
    assert missed.answered(4 * PERIOD, 0) == 3  # t_1, t_2, t_3 never arrived
    assert missed.answered(5 * PERIOD, 0) == 3


def test_an_answer_after_the_watchdog_counts_one():
    missed = MissedPeriods(PERIOD, WATCHDOG)
    missed.answered(0.0, 0)
    assert missed.answered(PERIOD, int(WATCHDOG * 1e9) + 1) == 1
    assert missed.answered(2 * PERIOD, int(WATCHDOG * 1e9)) == 1  # at the watchdog: still in time
