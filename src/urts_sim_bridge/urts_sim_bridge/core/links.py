"""Degraded links (issue 13, item 4): a best-effort stream that loses and delays messages, in sim time.

The paper's team shares one wireless network (Section III) and says nothing of its losses. Best-effort DDS
topics are the ones a lost sample is allowed to hit, so this is where the sim injects them: each message is
lost with probability ``drop`` (independently, from a generator seeded by the scenario seed and the stream, so
a run is reproducible), and each one kept is held ``delay`` sim seconds, in order. The reliable streams (the
lockstep's measurements and commands, the map, tasks and plans) are left alone: DDS resends what they lose,
so on them a lossy network shows as latency, which the lockstep absorbs.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator

import numpy as np


class DegradedLink:
    """One stream through a link of ``quality`` (urts_common.scenario.Links: ``drop``, ``delay``): :meth:`send`
    messages in, :meth:`due` them out."""

    def __init__(self, quality, seed: int = 0, stream: int = 0):
        if not 0.0 <= quality.drop < 1.0 or quality.delay < 0.0:
            raise ValueError(f"drop must be in [0, 1) and delay non-negative, got {quality}")
        self.quality = quality
        self._rng = np.random.default_rng([int(seed), int(stream), 0x11A4])
        self._held: deque[tuple[float, object]] = deque()
        self.sent = 0
        self.dropped = 0

    def send(self, t: float, message) -> None:
        """Hand ``message`` to the link at sim time ``t``."""
        self.sent += 1
        if self.quality.drop and self._rng.random() < self.quality.drop:
            self.dropped += 1
            return
        self._held.append((t + self.quality.delay, message))

    def due(self, t: float) -> Iterator:
        """The messages whose delay is over at sim time ``t``, oldest first."""
        while self._held and self._held[0][0] <= t + 1e-9:
            yield self._held.popleft()[1]
