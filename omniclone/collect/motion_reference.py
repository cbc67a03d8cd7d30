"""The reference provider of a motion file followed by `omniclone_g1` in the same process: the clip at the robot's own time.

`lerobot-record --teleop.type=omniclone_teleop --teleop.motion=FILE` plays a clip. The command that
an action carries has no root translation, so the robot loop follows the clip itself (as it follows a
live UDP stream, `teleop.udp_frame_source`): each tick it tracks the clip's next 50 Hz frame, with the look-ahead
the tracker reads, root translation and velocity included. The clip advances one frame per control
tick of the robot, so reference and robot share one clock: a starved recorder, the sim back-end's
slewed clock and `--robot.sim_clock=lockstep` slow both alike. The clip is placed where the robot
stands when it engages (its xy and heading), engaged through the reference supervisor's ramp (`runtime.supervisor`), looped
with each pass continuing where the last ended, and placed anew at each episode reset.
"""

from __future__ import annotations

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.frame_kinematics import FrameKinematics
from omniclone.embodiment.state import RobotState
from omniclone.motion.clip import MotionClip
from omniclone.motion.frame import ReferenceFrame
from omniclone.runtime.clock import robot_time_ns
from omniclone.runtime.frame_buffer import BufferedFrame, BufferTick
from omniclone.runtime.loop import TickRecord
from omniclone.runtime.rate import Tick
from omniclone.runtime.supervisor import WAITING, ReferenceSupervisor, SupervisorConfig


class MotionReference:
    """`runtime.loop.ReferenceProvider` over a clip: frame k at the k-th tick after engaging, placed at the robot."""

    def __init__(self, clip: MotionClip, *, loop: bool, ramp_s: float) -> None:
        self.clip = clip
        self.loop = loop
        self.config = SupervisorConfig(stale_timeout_s=1e9, safe_hold="stand", ramp_s=ramp_s)  # a file never goes stale
        self.kinematics = FrameKinematics()  # the loop thread's own
        self.supervisor = None
        self.tracked: ReferenceFrame | None = None  # what the latest tick tracked (window[0])
        self._passes: list[MotionClip] = []
        self._first_pass = 0  # the loop pass of the frame the clip was last placed at
        self._frames: dict[int, ReferenceFrame] = {}  # by tick index: the same objects from tick to tick (the tracker caches per frame)
        self._k = 0
        self._replace = False

    @property
    def mode(self) -> str:
        return self.supervisor.mode if self.supervisor is not None else WAITING

    def begin(self, state: RobotState, hands: np.ndarray, horizon: int) -> list[ReferenceFrame]:
        self._engage(state, 0)
        window = self.supervisor.step(robot_time_ns(state), BufferTick(None, False, 0, [], 0), None, state, horizon)
        self.tracked = window[0]
        return window

    def _engage(self, state: RobotState, k: int) -> None:
        """Place the clip so that its k-th frame is where the robot stands, and ramp into it from the robot's pose."""
        i = k % self.clip.num_frames if self.loop else min(k, self.clip.num_frames - 1)
        yaw = float(rot.quat_yaw(np.asarray(state.root_quat, dtype=np.float64)))
        placed = self.clip.placed_at(i, float(state.root_pos[0]), float(state.root_pos[1]), yaw)
        self._passes = [placed]
        self._first_pass = k // self.clip.num_frames if self.loop else 0
        self._frames = {}
        self.supervisor = ReferenceSupervisor(self.config, state, self.kinematics)
        self.supervisor.restart_from(robot_time_ns(state), state)  # the ramp into the clip starts at the robot's pose

    def _frame(self, k: int) -> ReferenceFrame:
        """The clip's frame k ticks after the start of playback (looped passes continue where the last ended)."""
        frame = self._frames.get(k)
        if frame is not None:
            return frame
        n = self.clip.num_frames
        if not self.loop:
            frame = self._passes[0].frame(min(k, n - 1))
        else:
            p = k // n - self._first_pass
            while len(self._passes) <= p:
                last = self._passes[-1]
                yaw = float(rot.quat_yaw(last.root_quat[-1]))
                self._passes.append(self.clip.placed_at(0, float(last.root_pos[-1, 0]), float(last.root_pos[-1, 1]), yaw))
            frame = self._passes[p].frame(k % n)
        self._frames[k] = frame
        return frame

    def reference(self, tick: Tick, state: RobotState, hands: np.ndarray, horizon: int) -> list[ReferenceFrame]:
        if self._replace:
            self._replace = False
            self._engage(state, self._k)
        now = robot_time_ns(state)
        frames = [self._frame(self._k + j) for j in range(horizon + 1)]
        for old in [i for i in self._frames if i < self._k]:
            del self._frames[old]
        window = self.supervisor.step(now, BufferTick(BufferedFrame(self._k, 0, frames[0], now), True, 0, frames[1:], 0), now, state, horizon)
        self._k += 1
        self.tracked = window[0]
        return window

    def request_restart(self) -> None:
        """A new episode: place the clip at the robot again and ramp into it (the clip's time goes on)."""
        self._replace = True

    def restart_controller(self) -> bool:
        return False

    def finish(self, record: TickRecord) -> None:
        """Nothing to stamp: the frames come from a file."""

