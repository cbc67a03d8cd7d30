"""The robot's command buffer: the latest whole-body command, a safe hold when commands stop, and
the reference frame the controller tracks at each 50 Hz tick.

Modes, decided at every tick from the age of the latest command (robot clock) by the runtime's one
engage / hold state machine (`runtime.engage.Engagement`):
- HOLD before the first command and after `timeout_s` without one: the reference moves over
  `hold_blend_s` from wherever it was to the safe pose — the default standing pose, upright at the
  current heading, hands open, head at its default — and stays there;
- TRACK while commands are fresh: the latest command (zero-order hold between arrivals), blended in
  over `engage_blend_s` from the reference in force when tracking (re)starts, so the first command
  of a session never makes the targets jump.

Reference velocities are finite differences of the reference between consecutive ticks, low-pass
filtered (a command stream arriving with jitter would otherwise give spikes).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from omniclone import rotations as rot
from omniclone.collect.layout import Command, default_command
from omniclone.embodiment.state import RobotState
from omniclone.motion.frame import ReferenceFrame
from omniclone.runtime.engage import SAFE_HOLD, TRACKING, Engagement

VELOCITY_FILTER: float = 0.5  # weight of the newest finite difference in the velocity low-pass


@dataclass(frozen=True)
class HoldPolicy:
    timeout_s: float = 0.25
    hold_blend_s: float = 1.0
    engage_blend_s: float = 1.0


def blend_commands(a: Command, b: Command, w: float) -> Command:
    """(1 - w) a + w b, slerp for the waist orientation."""
    w = float(np.clip(w, 0.0, 1.0))
    return Command(
        (1 - w) * a.joint_pos + w * b.joint_pos,
        (1 - w) * a.hand_pos + w * b.hand_pos,
        rot.quat_canonical(rot.quat_slerp(a.waist_quat, b.waist_quat, np.array(w))),
        (1 - w) * a.head_pos + w * b.head_pos,
    )


class CommandBuffer:
    """Thread-safe: `push` from the caller's thread, `reference_at` from the control thread."""

    def __init__(self, policy: HoldPolicy = HoldPolicy()) -> None:
        self.policy = policy
        self._lock = threading.Lock()
        self._latest: Command | None = None
        self._latest_time = -np.inf
        self.received = 0
        # control-thread state
        self._engagement = Engagement(policy.engage_blend_s, policy.hold_blend_s)
        self._blend_from: Command | None = None
        self._current: Command | None = None
        self._prev: Command | None = None
        self._joint_vel = np.zeros(29)
        self._ang_vel = np.zeros(3)
        self.holds = 0  # times the buffer fell back to the safe hold

    def push(self, command: Command, now: float) -> None:
        with self._lock:
            self._latest = command
            self._latest_time = now
            self.received += 1

    def latest(self) -> tuple[Command | None, float]:
        with self._lock:
            return self._latest, self._latest_time

    @property
    def mode(self) -> str:
        """"track" while tracking commands, "hold" before the first and after they stopped."""
        return "track" if self._engagement.mode == TRACKING else "hold"

    def command_at(self, now: float, state: RobotState) -> Command:
        """The command to track at time `now` (robot clock), after the hold/engage logic."""
        latest, stamp = self.latest()
        fresh = latest is not None and now - stamp <= self.policy.timeout_s
        engagement = self._engagement
        if self._current is None:  # first tick: hold where the robot stands
            self._current = self._blend_from = self._safe_pose(state)
            engagement.restart_ramp(now, self.policy.hold_blend_s)
        changed = engagement.update(now, live=fresh, stale=not fresh)
        if changed is not None:
            self._blend_from = self._current
            self.holds += changed == SAFE_HOLD
        target = latest if engagement.mode == TRACKING else self._safe_pose(state, self._current)
        w = engagement.progress(now)
        self._current = blend_commands(self._blend_from, target, w) if w is not None else target.copy()
        return self._current

    def reference_at(self, now: float, dt: float, state: RobotState) -> tuple[Command, ReferenceFrame]:
        """The command in force and its `ReferenceFrame` for the controller.

        The command carries no root translation (the state carries none either), so the reference's
        root position is the robot's own and its linear velocity zero; joint and angular velocities
        are filtered finite differences of the reference between ticks.
        """
        cmd = self.command_at(now, state)
        if self._prev is not None and dt > 0:
            jv = (cmd.joint_pos - self._prev.joint_pos) / dt
            step = rot.quat_to_axis_angle(rot.quat_mul(cmd.waist_quat, rot.quat_conj(self._prev.waist_quat))) / dt
            self._joint_vel = (1 - VELOCITY_FILTER) * self._joint_vel + VELOCITY_FILTER * jv
            self._ang_vel = (1 - VELOCITY_FILTER) * self._ang_vel + VELOCITY_FILTER * step
        self._prev = cmd
        frame = ReferenceFrame(
            time=now,
            root_pos=np.asarray(state.root_pos, dtype=np.float64).copy(),
            root_quat=cmd.waist_quat.copy(),
            joint_pos=cmd.joint_pos.copy(),
            joint_vel=self._joint_vel.copy(),
            root_lin_vel=np.zeros(3),
            root_ang_vel=self._ang_vel.copy(),
            head_pos=cmd.head_pos.copy(),
            hand_pos=cmd.hand_pos.copy(),
        )
        return cmd, frame

    @staticmethod
    def _safe_pose(state: RobotState, current: Command | None = None) -> Command:
        yaw_source = current.waist_quat if current is not None else state.root_quat
        return default_command(float(rot.quat_yaw(np.asarray(yaw_source, dtype=np.float64))))
