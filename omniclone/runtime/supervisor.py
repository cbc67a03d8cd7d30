"""What the controller is asked to track each tick: the live stream, a ramp into it, or the safe hold
(the reference provider of `teleop serve`, the UDP stream and the motion file followed by `omniclone_g1`).

Modes: `waiting` (no frame yet: hold the standing pose), `tracking` (the buffer's frames),
`safe_hold` (no accepted packet for `stale_timeout_s`: ramp to the safe pose and stay there).
Every change of what is tracked — the first frame, entering or leaving the safe hold, a new
sender session — is a smooth ramp of `ramp_s` from the reference last commanded, so the robot
never sees a step in its reference; after an episode reset (`restart_from`) the ramp starts from
the pose the robot was put in. The controller keeps running throughout: a balancing
tracker keeps balancing while it is brought to the safe pose.
"""

from __future__ import annotations

from dataclasses import dataclass

from omniclone.embodiment.frame_kinematics import FrameKinematics
from omniclone.embodiment.state import RobotState
from omniclone.motion.frame import ReferenceFrame
from omniclone.runtime.engage import SAFE_HOLD, TRACKING, WAITING, Engagement
from omniclone.runtime.frame_buffer import BufferTick
from omniclone.runtime.reference import blend_window, pose_frame, smoothstep, standing_frame

__all__ = ["SAFE_HOLD", "TRACKING", "WAITING", "ModeChange", "ReferenceSupervisor", "SupervisorConfig"]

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
        self.engagement = Engagement(config.ramp_s * 1e9)
        self.changes: list[ModeChange] = []
        self._hold_frame = standing_frame(initial_state, 0.0, kinematics)
        self._last_output: list[ReferenceFrame] = [self._hold_frame]
        self._ramp_from: list[ReferenceFrame] = self._last_output
        self._session: int | None = None
        self.ramping = False

    @property
    def mode(self) -> str:
        return self.engagement.mode

    def step(self, now_ns: int, tick: BufferTick, last_accepted_ns: int | None, state: RobotState, horizon: int = 0,
             ramp_ns: int | None = None) -> list[ReferenceFrame]:
        """The reference window (1 + horizon frames) to track at `now_ns` (the clock of `last_accepted_ns`); ramps run on
        `ramp_ns` where given (a robot's own clock: a lock-step simulation's ramp spans its ticks, not wall time)."""
        clock = now_ns if ramp_ns is None else ramp_ns
        cfg = self.config
        stale = last_accepted_ns is None or now_ns - last_accepted_ns > cfg.stale_timeout_s * 1e9
        current = tick.current
        old = self.mode
        live = not stale and (current is not None if old == WAITING else tick.fresh)
        if old == TRACKING and stale:  # the hold frame of the safe hold is where the robot is now
            self._hold_frame = self._safe_frame(state, current)
        new = self.engagement.update(clock, live=live, stale=stale)
        if new is not None:
            self._ramp_from = self._last_output
            why = {WAITING: "first frame", SAFE_HOLD: "stream resumed"}.get(old) if new == TRACKING else f"no packet for {cfg.stale_timeout_s:g} s"
            self.changes.append(ModeChange(now_ns, old, new, why))
            if new == TRACKING:
                self._session = current.session if current is not None else None
        elif self.mode == TRACKING and current is not None and current.session != self._session:
            self._session = current.session
            self.changes.append(ModeChange(now_ns, TRACKING, TRACKING, "new sender session"))
            self._ramp_from = self._last_output
            self.engagement.restart_ramp(clock)

        if self.mode == TRACKING and current is not None:
            target = [current.frame] + tick.lookahead
        else:
            target = [self._hold_frame] * (1 + horizon)
        window = self._ramped(clock, target)
        self._last_output = window
        return window

    def restart_from(self, ramp_ns: int, state: RobotState) -> None:
        """The robot was just put into a new pose (an episode reset): ramp from that pose, at rest, into what is tracked
        or held now; a hold (waiting, safe hold) holds the standing pose where the robot now is."""
        self._last_output = self._ramp_from = [pose_frame(state, 0.0, self.kinematics)]
        if self.mode != TRACKING:
            self._hold_frame = standing_frame(state, 0.0, self.kinematics)
        self.engagement.restart_ramp(ramp_ns, self.engagement.engage if self.mode == TRACKING else self.engagement.hold)

    def _safe_frame(self, state: RobotState, current) -> ReferenceFrame:
        if self.config.safe_hold == "stand" or current is None:
            return standing_frame(state, current.frame.time if current is not None else 0.0, self.kinematics)
        return current.frame

    def _ramped(self, ramp_ns: int, target: list[ReferenceFrame]) -> list[ReferenceFrame]:
        alpha = self.engagement.progress(ramp_ns)
        self.ramping = alpha is not None
        if alpha is None:
            return target
        return blend_window(self._ramp_from, target, smoothstep(alpha), self.kinematics)
