"""Degraded links (core.links): the share lost, the delay, the order, reproducibility, and lossless by default."""

import pytest

from urts_common.scenario import Links
from urts_sim_bridge.core.links import DegradedLink


def play(link, steps=5000, period=0.1):
    """(time sent, time out) of every message that came out, sending one per period."""
    out = []
    for k in range(steps):
        t = k * period
        link.send(t, t)
        out += [(sent, t) for sent in link.due(t)]
    return out


def test_a_lossless_link_passes_every_message_at_once():
    link = DegradedLink(Links())
    assert Links().nominal and play(link, 100) == [(k * 0.1, k * 0.1) for k in range(100)]
    assert (link.sent, link.dropped) == (100, 0)


def test_a_lossy_link_loses_its_share_and_holds_the_rest_its_delay_in_order():
    link = DegradedLink(Links(drop=0.1, delay=0.25), seed=3, stream=1)
    out = play(link)
    assert link.sent == 5000 and 0.085 < link.dropped / link.sent < 0.115  # 10 % +- 3.5 sigma of 5000 draws
    # 0.25 s after it went in, on the first period boundary at or after that
    assert all(0.25 - 1e-9 <= late - sent < 0.25 + 0.1 for sent, late in out)
    assert [sent for sent, _ in out] == sorted(sent for sent, _ in out)
    assert len(out) == link.sent - link.dropped - 3  # the last 0.25 s are still held


def test_the_losses_are_the_seed_s_and_differ_between_streams():
    def lost(seed, stream):
        link = DegradedLink(Links(drop=0.3), seed, stream)
        return [sent for sent, _ in play(link, 300)]

    assert lost(1, 0) == lost(1, 0) and lost(1, 0) != lost(1, 1) and lost(1, 0) != lost(2, 0)


@pytest.mark.parametrize("quality", [Links(drop=1.0), Links(drop=-0.1), Links(delay=-1.0)])
def test_an_impossible_link_is_refused(quality):
    with pytest.raises(ValueError):
        DegradedLink(quality)
