"""The bridge's slower streams on whole control periods; its wall-time status and free-run passes."""

import pytest

from urts_sim_bridge.core.cadence import (
    CLOCK_PERIOD_S,
    COVERAGE_OBSERVE_PERIOD_S,
    COVERAGE_PUBLISH_PERIOD_S,
    DIAGNOSTICS_PERIOD_S,
    TF_PERIOD_S,
    RealTimeFactor,
    Schedule,
    Throttle,
    periods_in,
)

PERIOD_NS = 10_000_000


def test_a_stream_is_due_every_whole_number_of_periods_and_at_least_every_period():
    assert periods_in(0.1, PERIOD_NS) == 10
    assert periods_in(0.001, PERIOD_NS) == 1
    schedule = Schedule(PERIOD_NS, throttled_odom_period_s=0.1)
    assert schedule.stamp_ns(7) == 70_000_000
    assert [k for k in range(25) if schedule.throttled_odom(k)] == [0, 10, 20]
    assert [k for k in range(12) if schedule.tf(k)] == [0, 5, 10] and TF_PERIOD_S == 0.05
    assert [k for k in range(12) if schedule.clock(k)] == [0, 5, 10] and CLOCK_PERIOD_S == 0.05


def test_coverage_is_published_on_periods_that_observe_it():
    schedule = Schedule(PERIOD_NS, throttled_odom_period_s=0.1)
    k_observe = periods_in(COVERAGE_OBSERVE_PERIOD_S, PERIOD_NS)
    k_publish = periods_in(COVERAGE_PUBLISH_PERIOD_S, PERIOD_NS)
    observed = [k for k in range(3 * k_publish) if schedule.observe_coverage(k)]
    published = [k for k in range(3 * k_publish) if schedule.publish_coverage(k)]
    assert observed == list(range(0, 3 * k_publish, k_observe))
    assert published == [0, k_publish, 2 * k_publish] and set(published) <= set(observed)


def test_a_throttle_is_due_a_period_after_its_last_mark():
    throttle = Throttle(0.25)
    assert throttle.due(0.25) and not throttle.due(0.125)
    throttle.mark(1.0)
    assert not throttle.due(1.125) and throttle.due(1.25)


def test_the_real_time_factor_is_read_once_a_diagnostics_period_since_the_last_reading():
    rtf = RealTimeFactor(wall_now=10.0)
    assert rtf.read(10.0 + DIAGNOSTICS_PERIOD_S / 2, 0.4) is None
    assert rtf.read(10.0 + 2 * DIAGNOSTICS_PERIOD_S, 1.0) == pytest.approx(0.5 / DIAGNOSTICS_PERIOD_S)
    assert rtf.read(10.0 + 3 * DIAGNOSTICS_PERIOD_S, 1.0 + DIAGNOSTICS_PERIOD_S) == pytest.approx(1.0)
