"""What the controller is asked to track each tick: the live stream, a ramp into it, or the safe hold.

Modes: `waiting` (no frame yet: hold the standing pose), `tracking` (the buffer's frames),
`safe_hold` (no accepted packet for `stale_timeout_s`: ramp to the safe pose and stay there).
Every change of what is tracked — the first frame, entering or leaving the safe hold, a new
sender session — is a smooth ramp of `ramp_s` from the reference last commanded, so the robot
never sees a step in its reference. The controller keeps running throughout: a balancing
tracker keeps balancing while it is brought to the safe pose.
"""

from __future__ import annotations

from dataclasses import dataclass

from omniclone.embodiment.state import RobotState
from omniclone.motion.frame import ReferenceFrame
from omniclone.teleop.buffer import BufferTick
from omniclone.embodiment.frame_kinematics import FrameKinematics
from omniclone.teleop.reference import blend, smoothstep, standing_frame

WAITING = "waiting"
TRACKING = "tracking"
SAFE_HOLD = "safe_hold"

SAFE_HOLDS: tuple[str, ...] = ("stand", "last")  # ramp to the default standing pose where the robot is / keep the last good frame


@dataclass(frozen=True)
class SupervisorConfig:
    stale_timeout_s: float = 0.5
    safe_hold: str = "stand"
    ramp_s: float = 1.0

    def __post_init__(self) -> None:
        if self.safe_hold not in SAFE_HOLDS:
            raise ValueError(f"safe hold {self.safe_hold!r}: expected one of {SAFE_HOLDS}")
        if not self.stale_timeout_s > 0:
            raise ValueError(f"stale timeout must be positive, got {self.stale_timeout_s} s")
        if self.ramp_s < 0:
            raise ValueError(f"ramp must be >= 0 s, got {self.ramp_s}")


@dataclass(frozen=True)
class ModeChange:
    time_ns: int
    old: str
    new: str
    why: str


class ReferenceSupervisor:
    """Turns buffer ticks into the controller's reference window, with the stale timeout and ramps."""

    def __init__(self, config: SupervisorConfig, initial_state: RobotState, kinematics: FrameKinematics | None = None) -> None:
        self.config = config
        self.kinematics = kinematics
        self.mode = WAITING
        self.changes: list[ModeChange] = []
        self._hold_frame = standing_frame(initial_state, 0.0, kinematics)
        self._last_output: list[ReferenceFrame] = [self._hold_frame]
        self._ramp_from: list[ReferenceFrame] | None = None
        self._ramp_start_ns = 0
        self._session: int | None = None
        self.ramping = False

    def _switch(self, now_ns: int, mode: str, why: str) -> None:
        self.changes.append(ModeChange(now_ns, self.mode, mode, why))
        self.mode = mode
        self._start_ramp(now_ns)

    def _start_ramp(self, now_ns: int) -> None:
        self._ramp_from = self._last_output
        self._ramp_start_ns = now_ns

    def step(self, now_ns: int, tick: BufferTick, last_accepted_ns: int | None, state: RobotState, horizon: int = 0) -> list[ReferenceFrame]:
        """The reference window (1 + horizon frames) to track at `now_ns`."""
        cfg = self.config
        stale = last_accepted_ns is None or now_ns - last_accepted_ns > cfg.stale_timeout_s * 1e9
        current = tick.current
        if self.mode == WAITING and current is not None and not stale:
            self._session = current.session
            self._switch(now_ns, TRACKING, "first frame")
        elif self.mode == TRACKING and stale:
            self._enter_safe_hold(now_ns, state, current)
        elif self.mode == SAFE_HOLD and not stale and tick.fresh:
            self._session = current.session if current is not None else None
            self._switch(now_ns, TRACKING, "stream resumed")
        elif self.mode == TRACKING and current is not None and current.session != self._session:
            self._session = current.session
            self.changes.append(ModeChange(now_ns, TRACKING, TRACKING, "new sender session"))
            self._start_ramp(now_ns)

        if self.mode == TRACKING and current is not None:
            target = [current.frame] + tick.lookahead
        else:
            target = [self._hold_frame] * (1 + horizon)
        window = self._ramped(now_ns, target)
        self._last_output = window
        return window

    def _enter_safe_hold(self, now_ns: int, state: RobotState, current) -> None:
        if self.config.safe_hold == "stand" or current is None:
            self._hold_frame = standing_frame(state, current.frame.time if current is not None else 0.0, self.kinematics)
        else:
            self._hold_frame = current.frame
        self._switch(now_ns, SAFE_HOLD, f"no packet for {self.config.stale_timeout_s:g} s")

    def _ramped(self, now_ns: int, target: list[ReferenceFrame]) -> list[ReferenceFrame]:
        if self._ramp_from is None:
            self.ramping = False
            return target
        ramp_ns = self.config.ramp_s * 1e9
        alpha = 1.0 if ramp_ns <= 0 else (now_ns - self._ramp_start_ns) / ramp_ns
        if alpha >= 1.0:
            self._ramp_from = None
            self.ramping = False
            return target
        self.ramping = True
        w = smoothstep(alpha)
        src = self._ramp_from
        return [blend(src[min(k, len(src) - 1)], t, w, self.kinematics) for k, t in enumerate(target)]
