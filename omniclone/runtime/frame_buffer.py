"""The FIFO frame buffer between the network and the 50 Hz loop: a fixed delay of f frames, zero-order hold
(filled by the teleop receiver; its `BufferTick` is what `runtime.supervisor` reads).

Frames enter in sequence order as they arrive. Each one becomes due (f - 1) control periods after
the instant it was captured (mapped onto this clock along the fastest path), so the FIFO holds
about f frames and absorbs that much network jitter. At every tick the loop releases the newest
due frame; frames overtaken by a newer due one are skipped (after a burst, latency recovers at
once), and when nothing new is due — a lost, late or interrupted stream — the last released frame
is held (zero-order hold). Frames still queued give controllers a look-ahead window.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass, field

from omniclone.embodiment.timing import POLICY_DT
from omniclone.motion.frame import ReferenceFrame

DEFAULT_DEPTH: int = 2


@dataclass
class FrameStamps:
    """Where a frame was when, on this host's monotonic clock (ns); 0 = not reached."""

    capture: int = 0
    retargeted: int = 0
    sent: int = 0
    arrival: int = 0  # the kernel's receive timestamp (or the receive call's return when unavailable)
    received: int = 0  # the receive call returned
    buffered: int = 0  # validated and queued
    released: int = 0  # taken by the control loop
    policy: int = 0  # the controller returned
    pd_target: int = 0  # PD targets through the target limits, handed to the back-end's write
    same_clock: bool = True  # sender stamps are exact (same machine); else mapped along the fastest path


@dataclass
class BufferedFrame:
    sequence: int
    session: int
    frame: ReferenceFrame
    due_ns: int
    stamps: FrameStamps = field(default_factory=FrameStamps)


@dataclass
class BufferTick:
    """What one control tick gets from the buffer."""

    current: BufferedFrame | None  # the frame to track now (None before the first frame)
    fresh: bool  # current was released at this tick (False: held)
    skipped: int  # due frames overtaken by a newer due frame at this tick
    lookahead: list[ReferenceFrame]  # reference[1..horizon], the last known frame repeated where none is queued
    depth: int  # frames still queued


@dataclass
class BufferCounters:
    pushed: int = 0
    released: int = 0
    skipped: int = 0
    held: int = 0  # ticks that repeated the last frame
    empty: int = 0  # ticks before any frame
    overflow: int = 0  # frames dropped because the queue reached its capacity


class FrameBuffer:
    """FIFO of `depth` frames at the control rate with zero-order hold (thread-safe: network thread pushes, loop ticks)."""

    def __init__(self, depth: int = DEFAULT_DEPTH, period_s: float = POLICY_DT, capacity: int | None = None) -> None:
        if depth < 1:
            raise ValueError(f"buffer depth must be at least 1 frame, got {depth}")
        capacity = max(64, 4 * depth) if capacity is None else capacity
        if capacity < depth:
            raise ValueError(f"buffer capacity {capacity} is below its depth {depth}")
        self.depth = depth
        self.period_ns = int(round(period_s * 1e9))
        self.delay_ns = (depth - 1) * self.period_ns
        self.capacity = capacity
        self.counters = BufferCounters()
        self._queue: deque[BufferedFrame] = deque()
        self._lock = threading.Lock()
        self._pushed = threading.Condition(self._lock)  # notified with every push (a lock-step loop waits on it)
        self.current: BufferedFrame | None = None

    def push(self, sequence: int, session: int, frame: ReferenceFrame, capture_local_ns: int, stamps: FrameStamps) -> BufferedFrame:
        """Queue a frame (sequence already checked); it falls due `delay_ns` after its mapped capture instant."""
        item = BufferedFrame(sequence, session, frame, capture_local_ns + self.delay_ns, stamps)
        with self._lock:
            self._queue.append(item)
            self.counters.pushed += 1
            if len(self._queue) > self.capacity:
                self._queue.popleft()
                self.counters.overflow += 1
            self._pushed.notify_all()
        return item

    def wait_for_frame(self, timeout_s: float) -> bool:
        """Block until a frame waits in the queue, not yet released (True), or `timeout_s` passes (False)."""
        with self._pushed:
            return self._pushed.wait_for(lambda: len(self._queue) > 0, timeout_s)

    def __len__(self) -> int:
        return len(self._queue)

    def clear(self) -> None:
        with self._lock:
            self._queue.clear()

    def tick(self, now_ns: int, horizon: int = 0) -> BufferTick:
        """Release the newest due frame (or hold the last one) and build the look-ahead window."""
        with self._lock:
            q = self._queue
            last_due = -1
            for i, item in enumerate(q):
                if item.due_ns <= now_ns:
                    last_due = i
            skipped = max(last_due, 0)
            fresh = last_due >= 0
            c = self.counters
            if fresh:
                for _ in range(skipped):
                    q.popleft()
                self.current = q.popleft()
                self.current.stamps.released = now_ns
                c.released += 1
                c.skipped += skipped
            elif self.current is not None:
                c.held += 1
            else:
                c.empty += 1
            lookahead: list[ReferenceFrame] = []
            if horizon > 0 and self.current is not None:
                latest = self.current.frame
                queued = list(q)
                j = 0
                for k in range(1, horizon + 1):
                    t = now_ns + k * self.period_ns
                    while j < len(queued) and queued[j].due_ns <= t:
                        latest = queued[j].frame
                        j += 1
                    lookahead.append(latest)
            return BufferTick(self.current, fresh, skipped, lookahead, len(q))
