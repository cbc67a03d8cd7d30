"""Sequence checks: only frames newer than the newest accepted one pass (no duplicates, replays or stale reorders).

Senders number packets from their wall-clock microseconds upwards, so a restarted sender (a new
session) continues above its previous run, while a recorded packet replayed later — from this
session or an older one — is never newer than what was already accepted.
"""

from __future__ import annotations

from collections import deque

ACCEPT = "accept"
DUPLICATE = "duplicate"  # this sequence number was accepted already: a network duplicate or a replay
OUT_OF_ORDER = "out_of_order"  # older than the newest accepted frame, never seen: overtaken on the way
OLD_SESSION = "old_session"  # another session's sequence at or below the newest accepted: a replay or a sender clock behind


class SequenceFilter:
    """Accepts strictly increasing sequence numbers and says why it refuses the others."""

    def __init__(self, memory: int = 4096) -> None:
        self.memory = memory
        self.session: int | None = None
        self.newest: int | None = None
        self._recent: deque[int] = deque()
        self._recent_set: set[int] = set()

    def check(self, session: int, sequence: int) -> str:
        """ACCEPT (and remember it) or the reason for refusing; a new session is accepted only above the newest."""
        if self.newest is not None and sequence <= self.newest:
            if session != self.session:
                return OLD_SESSION
            return DUPLICATE if sequence in self._recent_set else OUT_OF_ORDER
        self.session = session
        self.newest = sequence
        self._recent.append(sequence)
        self._recent_set.add(sequence)
        if len(self._recent) > self.memory:
            self._recent_set.discard(self._recent.popleft())
        return ACCEPT
