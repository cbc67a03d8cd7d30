"""The one engage / hold state machine of the loops that follow a live command: waiting, tracking, safe hold, and the ramp of each change.

`waiting` (nothing to track yet) -> `tracking` once input is live; `tracking` -> `safe_hold` when it
goes stale; `safe_hold` -> `tracking` when it is live again. Every change, and a caller's
`restart_ramp` (a new sender session), starts a ramp: `progress(now)` runs from 0 to 1 over the
ramp's span (`engage` into tracking, `hold` into the safe hold) and is None once it is complete.
What is blended, and how (smoothstep or linear, frames or commands), is the caller's:
`runtime.supervisor.ReferenceSupervisor` (teleop serve, the UDP stream of omniclone_g1) and
`collect.command_buffer.CommandBuffer` (omniclone_g1's LeRobot actions). Times are in whatever unit the
caller uses for `now` and the spans (ns or s), consistently.
"""

from __future__ import annotations

WAITING = "waiting"
TRACKING = "tracking"
SAFE_HOLD = "safe_hold"


class Engagement:
    """Mode and ramp of a loop following live input (see the module docstring)."""

    def __init__(self, engage: float, hold: float | None = None) -> None:
        self.engage = engage
        self.hold = engage if hold is None else hold
        self.mode = WAITING
        self._start: float | None = None
        self._span = 0.0

    def update(self, now: float, *, live: bool, stale: bool) -> str | None:
        """Apply this instant's input (`live`: there is input to engage on; `stale`: tracking must stop); returns the new mode if it changed."""
        if self.mode != TRACKING and live:
            return self._to(TRACKING, now)
        if self.mode == TRACKING and stale:
            return self._to(SAFE_HOLD, now)
        return None

    def restart_ramp(self, now: float, span: float | None = None) -> None:
        """Ramp again from what is commanded now (default span: `engage`), the mode unchanged."""
        self._start, self._span = now, self.engage if span is None else span

    def progress(self, now: float) -> float | None:
        """How far the ramp in force is, in [0, 1); None when none is (complete, or never started)."""
        if self._start is None:
            return None
        alpha = 1.0 if self._span <= 0 else (now - self._start) / self._span
        if alpha >= 1.0:
            self._start = None
            return None
        return alpha

    def _to(self, mode: str, now: float) -> str:
        self.mode = mode
        self.restart_ramp(now, self.engage if mode == TRACKING else self.hold)
        return mode
