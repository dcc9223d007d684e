"""Exact-time synchronisation of message streams by header stamp (what message_filters' TimeSynchronizer does;
that package has no PyPI wheel)."""

from __future__ import annotations

from collections.abc import Sequence


class StampSync:
    """Collects the latest value of each stream per stamp and hands over the set once every stream has one.

    Sets older than a completed one are dropped (a stream that skipped a stamp), and at most ``keep`` stamps
    wait, so a stream that stops does not grow the buffer.
    """

    def __init__(self, streams: Sequence[str], keep: int = 20):
        self.streams = tuple(streams)
        self.keep = keep
        self._waiting: dict[int, dict] = {}

    def add(self, stream: str, stamp_ns: int, value) -> dict | None:
        """Store ``value`` of ``stream`` at ``stamp_ns``; return {stream: value} when that stamp is complete."""
        entry = self._waiting.setdefault(stamp_ns, {})
        entry[stream] = value
        if len(entry) < len(self.streams):
            if len(self._waiting) > self.keep:
                del self._waiting[min(self._waiting)]
            return None
        for stamp in [s for s in self._waiting if s <= stamp_ns]:
            del self._waiting[stamp]
        return entry
