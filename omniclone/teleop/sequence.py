"""Sequence checks: which sender drives the robot, and which of its frames are new enough to track.

One session (a sender process, by its random id) holds the stream at a time. Its frames pass only
when newer than the newest accepted one (no duplicates, replays or stale reorders) and not
implausibly far ahead of it. The rules, chosen so that no single datagram — signed or not, however
extreme its numbers — can lock out a later honest sender:

- **Bounded jumps.** A session's sequence may advance by at most `max_jump` plus `max_rate_hz`
  times the seconds since its newest accepted frame: a sender adds one per packet, so an honest
  gap is the packets lost meanwhile. A number beyond that (2^64 - 1, say) is refused as `jump`
  and changes nothing.
- **Takeover.** Another session takes over only once the current one has been silent (no
  accepted frame) for `takeover_s`; until then its packets are refused as `busy`. A new session
  starts wherever it numbers: its first frame is not compared with other sessions' numbers, so
  a sender whose wall clock is behind, or one after a forged huge number, is accepted.
- **Replays.** The last `session_memory` sessions are remembered with their newest number; a
  remembered session comes back only above it (else `old_session`), so a recorded stream
  replayed later is refused. With a key (`wire.decode` checks the tag before this filter runs)
  only key holders create sessions, so the memory is never flooded.
"""

from __future__ import annotations

from collections import OrderedDict, deque
from dataclasses import dataclass

ACCEPT = "accept"
DUPLICATE = "duplicate"  # this sequence number was accepted already: a network duplicate or a replay
OUT_OF_ORDER = "out_of_order"  # older than the newest accepted frame, never seen: overtaken on the way
OLD_SESSION = "old_session"  # a remembered session at or below its newest accepted number: a replay
JUMP = "jump"  # further ahead of the session's newest than a sender can have moved meanwhile
BUSY = "busy"  # another session holds the stream (it sent within the takeover time)

OUTCOMES: tuple[str, ...] = (DUPLICATE, OUT_OF_ORDER, OLD_SESSION, JUMP, BUSY)


@dataclass(frozen=True)
class SequencePolicy:
    """The bounds of `SequenceFilter` (see the module docstring)."""

    max_jump: int = 256  # packets a session may skip at once, however little time passed
    max_rate_hz: float = 2000.0  # plus this many per second since its newest accepted frame
    takeover_s: float = 0.2  # silence of the current session after which another may take over
    session_memory: int = 4096  # sessions remembered for replay protection

    def __post_init__(self) -> None:
        if self.max_jump < 1 or self.max_rate_hz < 0 or self.takeover_s < 0 or self.session_memory < 1:
            raise ValueError(f"invalid sequence policy {self}")

    def allowed_jump(self, elapsed_ns: int) -> int:
        return self.max_jump + int(max(elapsed_ns, 0) * self.max_rate_hz / 1e9)


class SequenceFilter:
    """Accepts each session's increasing, plausibly numbered frames, one session at a time, and says why it refuses the others."""

    def __init__(self, memory: int = 4096, policy: SequencePolicy | None = None) -> None:
        self.memory = memory  # recent sequence numbers of the current session, for telling duplicates apart
        self.policy = policy or SequencePolicy()
        self.session: int | None = None  # the session holding the stream
        self.newest: int | None = None  # its newest accepted sequence number
        self.last_ns: int | None = None  # when that frame arrived
        self._sessions: OrderedDict[int, tuple[int, int]] = OrderedDict()  # session -> (newest, arrival ns), oldest first
        self._recent: deque[int] = deque()
        self._recent_set: set[int] = set()

    def check(self, session: int, sequence: int, now_ns: int) -> str:
        """ACCEPT (and remember it) or the reason for refusing; nothing changes on a refusal."""
        policy = self.policy
        if session == self.session:
            assert self.newest is not None and self.last_ns is not None
            if sequence <= self.newest:
                return DUPLICATE if sequence in self._recent_set else OUT_OF_ORDER
            if sequence - self.newest > policy.allowed_jump(now_ns - self.last_ns):
                return JUMP
        else:
            known = self._sessions.get(session)
            if known is not None:
                if sequence <= known[0]:
                    return OLD_SESSION
                if sequence - known[0] > policy.allowed_jump(now_ns - known[1]):
                    return JUMP
            if self.last_ns is not None and now_ns - self.last_ns < policy.takeover_s * 1e9:
                return BUSY
            self._recent.clear()
            self._recent_set.clear()
        self.session = session
        self.newest = sequence
        self.last_ns = now_ns
        self._sessions[session] = (sequence, now_ns)
        self._sessions.move_to_end(session)
        if len(self._sessions) > policy.session_memory:
            self._sessions.popitem(last=False)
        self._recent.append(sequence)
        self._recent_set.add(sequence)
        if len(self._recent) > self.memory:
            self._recent_set.discard(self._recent.popleft())
        return ACCEPT
