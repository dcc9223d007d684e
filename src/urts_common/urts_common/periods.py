"""Streams slower than the control period, on whole numbers of periods: one rule for every node that decimates."""

from __future__ import annotations


def periods_in(seconds: float, period_ns: int) -> int:
    """Control periods in ``seconds`` of sim time (at least one)."""
    return max(1, round(seconds * 1e9 / period_ns))


def on_grid(stamp_ns: int, period_ns: int, every_s: float) -> bool:
    """Whether the period stamped ``stamp_ns`` is one of those every ``every_s`` sim s (t = 0 is)."""
    return round(stamp_ns / period_ns) % periods_in(every_s, period_ns) == 0
