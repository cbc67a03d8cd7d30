"""The reference provider of a live teleop stream: the FIFO's frame of each tick, through the supervisor.

Used by `teleop serve` (`server.TeleopReference` adds the phase lock and its log) and by
`omniclone_g1` when `lerobot-record --teleop.source=udp` runs in the same process
(`teleop.udp_frame_source`): both give the tracker the same window, the released frame and the FIFO's
look-ahead, with the body positions the receiver computed (FK runs once, in the receiver). Staleness is
judged on the wall clock the packets arrive on; ramps run on the robot's own clock (`RobotState.time`), so a
lock-step simulation ramps over the same ticks however fast it runs.
"""

from __future__ import annotations

import numpy as np

from omniclone.embodiment.frame_kinematics import FrameKinematics
from omniclone.embodiment.state import RobotState
from omniclone.motion.frame import ReferenceFrame
from omniclone.runtime.clock import monotonic_ns, robot_time_ns
from omniclone.runtime.loop import TickRecord
from omniclone.runtime.rate import Tick
from omniclone.runtime.frame_buffer import BufferTick, FrameBuffer
from omniclone.teleop.receiver import Receiver
from omniclone.runtime.supervisor import TRACKING, WAITING, ReferenceSupervisor, SupervisorConfig


class StreamReference:
    """`runtime.loop.ReferenceProvider` over a receiver's FIFO; stamps each tracked frame's `policy` and `pd_target`."""

    def __init__(self, buffer: FrameBuffer, receiver: Receiver, config: SupervisorConfig, kinematics: FrameKinematics | None = None) -> None:
        self.buffer = buffer
        self.receiver = receiver
        self.config = config
        self.kinematics = kinematics if kinematics is not None else FrameKinematics()  # the loop thread's own
        self.supervisor: ReferenceSupervisor | None = None
        self.btick: BufferTick | None = None  # this tick's release
        self.stages: dict[str, int] | None = None  # the tracked frame's latency stages (None: no fresh frame tracked)
        self.tracked: ReferenceFrame | None = None  # the reference the latest tick tracked (window[0])
        self._restarted = False  # an episode reset put the robot into a new pose since the last tick

    @property
    def mode(self) -> str:
        return self.supervisor.mode if self.supervisor is not None else WAITING

    def begin(self, state: RobotState, hands: np.ndarray, horizon: int) -> list[ReferenceFrame]:
        self.supervisor = ReferenceSupervisor(self.config, state, self.kinematics)
        window = self.supervisor.step(monotonic_ns(), BufferTick(None, False, 0, [], 0), None, state, horizon, robot_time_ns(state))
        self.tracked = window[0]
        return window

    def released(self, now_ns: int, btick: BufferTick) -> None:
        """Called with each tick's release before the supervisor runs (the phase lock of `teleop serve`)."""

    def reference(self, tick: Tick, state: RobotState, hands: np.ndarray, horizon: int) -> list[ReferenceFrame]:
        now = tick.woke_ns
        if self._restarted:
            self._restarted = False
            self.supervisor.restart_from(robot_time_ns(state), state)
        btick = self.btick = self.buffer.tick(now, horizon)
        self.released(now, btick)
        window = self.supervisor.step(now, btick, self.receiver.last_accepted_ns, state, horizon, robot_time_ns(state))
        self.tracked = window[0]
        return window

    def wait_for_frame(self, timeout_s: float) -> bool:
        """Lock-step: block until the FIFO holds a frame not yet released (True) or `timeout_s` passes (False), so that
        simulated time waits for the stream's next frame instead of holding the last one."""
        return self.buffer.wait_for_frame(timeout_s)

    def restart_controller(self) -> bool:
        return False

    def request_restart(self) -> None:
        """An episode reset (`omniclone_g1`, between two ticks): the frames still queued were sent for the robot before
        it, and are dropped; the next tick ramps from the robot's new pose into the stream's next frame."""
        self.buffer.clear()
        self._restarted = self.supervisor is not None

    def finish(self, record: TickRecord) -> None:
        btick = self.btick
        tracked = btick.current if btick is not None else None
        self.stages = None
        if btick is not None and btick.fresh and self.mode == TRACKING and tracked is not None and record.error is None:
            tracked.stamps.policy = record.stamps_ns["policy"]
            tracked.stamps.pd_target = record.stamps_ns["limits"]
            self.stages = self.on_frame(tracked.stamps)

    def on_frame(self, stamps) -> dict[str, int] | None:
        """A fresh frame reached its PD target (`teleop serve` adds it to its latency statistics)."""
        return None
