"""core.landing_exchange: when a controller that asked for a landing move may answer again."""

from urts_control.core.landing_exchange import LandingExchange


def test_answers_wait_for_the_reply_to_the_request_and_only_that_one():
    exchange = LandingExchange(timeout_s=2.0)
    assert exchange.waiting(0.0) == (False, None)
    exchange.sent(1_230_000_000, wall_s=10.0)
    assert exchange.waiting(11.0) == (True, None)
    assert not exchange.replied(1_220_000_000, None)  # an older request's reply
    assert exchange.waiting(11.5) == (True, None)
    assert exchange.replied(1_230_000_000, 1.48)
    assert exchange.waiting(11.5) == (False, None)
    assert not exchange.replied(1_230_000_000, None)  # twice


def test_windows_that_reach_no_further_than_the_moved_one_are_stale():
    exchange = LandingExchange()
    assert not exchange.stale(0.5)
    exchange.sent(1_000_000_000, 0.0)
    exchange.replied(1_000_000_000, 1.25)
    assert exchange.stale(1.2) and exchange.stale(1.25) and not exchange.stale(1.3)
    exchange.sent(2_000_000_000, 0.0)
    exchange.replied(2_000_000_000, None)  # not moved: the stream before it stands
    assert exchange.stale(1.25) and not exchange.stale(2.3)


def test_a_reply_that_does_not_come_releases_the_wait_with_a_warning():
    exchange = LandingExchange(timeout_s=2.0)
    exchange.sent(1_000_000_000, wall_s=5.0)
    waiting, warning = exchange.waiting(7.5)
    assert not waiting and "1.000 s" in warning
    assert exchange.waiting(8.0) == (False, None)
