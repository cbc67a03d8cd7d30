"""Phase lock of the fixed-rate loop onto the incoming stream: ticks land just after frames fall due.

The loop and the operator's sender both run at 50 Hz on clocks that are not aligned, so a frame
that becomes due (its capture instant plus the FIFO's deliberate delay) waits anywhere between 0
and one period for the next tick: on average half a period of latency for nothing. The loop may
take any phase, so after every freshly released frame it measures how long the frame waited past
its due instant (frames that arrived late are left out: they carry the link's jitter) and moves its future deadlines a little towards a small
target wait. Each move is bounded (0.25 ms per tick by default: a 10 ms error is gone in under a
second) and stays well inside the loop's 1 ms period-jitter budget; the error is wrapped to half a period so the lock takes the short
way round when a tick sits just before the due instant. The first on-time frame of each sender
session is acquired at once (one period of the loop is lengthened or shortened by up to half a
period, before that stream is tracked), after which only the bounded steps follow the stream.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PhaseLockConfig:
    enabled: bool = True
    target_wait_s: float = 0.002  # margin between a frame being ready and the tick that releases it
    gain: float = 0.2  # share of the phase error corrected per tick
    max_step_s: float = 0.00025  # largest shift of the deadlines per tick


class PhaseLock:
    """Turns each fresh frame's wait (tick time - ready time) into a bounded shift of the loop's deadlines."""

    def __init__(self, period_ns: int, config: PhaseLockConfig = PhaseLockConfig()) -> None:
        if period_ns <= 0:
            raise ValueError(f"period must be positive, got {period_ns} ns")
        self.config = config
        self.period_ns = period_ns
        self.target_ns = int(config.target_wait_s * 1e9)
        self.max_step_ns = int(config.max_step_s * 1e9)
        self.total_shift_ns = 0
        self.updates = 0
        self.acquisitions = 0
        self._session: int | None = None

    def shift_for(self, wait_ns: int, session: int | None = None) -> int:
        """Nanoseconds to move the next deadlines (negative: earlier) after a frame waited `wait_ns` past due.

        A `session` not seen before is acquired in one move; otherwise the move is bounded."""
        if not self.config.enabled:
            return 0
        half = self.period_ns // 2
        error = (wait_ns - self.target_ns + half) % self.period_ns - half  # in [-period/2, period/2)
        if session is not None and session != self._session:
            self._session = session
            self.acquisitions += 1
            step = -error
        else:
            step = int(-self.config.gain * error)
            step = max(-self.max_step_ns, min(self.max_step_ns, step))
        self.total_shift_ns += step
        self.updates += 1
        return step
