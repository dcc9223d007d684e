"""The controller's side of step adjustment's exchange with the motion planner: when it may answer a period.

A servo biped's stabilizer asks for a landing move at t_d (urts_motion.core.step_adjustment.LandingWatch); the
motion planner moves the landing and sends the reference from t_d + T on (urts_motion.core.walk_sequencer's
``amend_landing``), or says why not. The controller answers t_d at once and no later period before that reply:
so the sim never steps on a reference that is being changed, and a run depends on the request's stamp, not on how
long the replanning took (as the reference lockstep for the windows themselves). A reply that does not come
within ``timeout_s`` of wall time (no motion planner, or one that died) releases the wait, with a warning.

Windows sent before the move may still arrive after the reply when the two nodes are in different processes (DDS
orders one topic's messages, not two topics'); the moved window reaches the committed end and every later window
reaches further, so a window that reaches no further than the moved one is stale.
"""

from __future__ import annotations

import math

#: Wall s a controller waits for the motion planner's reply (the sim's lockstep watchdog is 5 s by default).
REPLY_TIMEOUT_S = 2.0


class LandingExchange:
    def __init__(self, timeout_s: float = REPLY_TIMEOUT_S):
        self.timeout_s = timeout_s
        self.awaiting = None  # stamp (ns) of the request without a reply
        self.sent_at = 0.0  # wall s
        self.moved_until = -math.inf  # sim s: the end of the last moved window

    def sent(self, stamp_ns: int, wall_s: float) -> None:
        self.awaiting, self.sent_at = stamp_ns, wall_s

    def waiting(self, wall_s: float) -> tuple[bool, str | None]:
        """(whether answers still wait for the reply, a warning when the wait just timed out)."""
        if self.awaiting is None:
            return False, None
        if wall_s - self.sent_at <= self.timeout_s:
            return True, None
        stamp, self.awaiting = self.awaiting, None
        return False, f"no step adjustment reply to {stamp * 1e-9:.3f} s within {self.timeout_s:g} s: going on"

    def replied(self, stamp_ns: int, moved_until: float | None) -> bool:
        """The reply to the request of ``stamp_ns`` (``moved_until``: its window's end, None when not moved);
        whether it is the awaited one (False: a stale or foreign reply, ignored)."""
        if stamp_ns != self.awaiting:
            return False
        self.awaiting = None
        if moved_until is not None:
            self.moved_until = moved_until
        return True

    def stale(self, window_end: float) -> bool:
        """Whether a reference window is one sent before the last move (module docstring)."""
        return window_end <= self.moved_until + 1e-9
