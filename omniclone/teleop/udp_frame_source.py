"""`--teleop.source=udp`: the operator's reference frames from OmniClone's teleop UDP receiver.

Frames arrive from `omniclone teleop send` (a live retargeter, a BVH or a motion file) in the teleop
wire format, are checked (size, version, ranges, HMAC key when required, sequence), and go through the
receiver's FIFO of `buffer` frames with zero-order hold — the same path as `omniclone teleop serve`.
When no packet has been accepted for `stale_timeout_s` the source reports the default standing pose at
the operator's last heading, so a lost operator makes the robot stand rather than freeze mid-motion.

Look-ahead: while the source runs, `omniclone_g1` connected in the same process (lerobot-record,
lerobot-teleoperate) follows the stream itself (`live_source().follow`): its control loop takes each
tick's frame and the FIFO's look-ahead through the reference supervisor (`runtime.supervisor`), exactly as `teleop serve` does,
and the teleoperator's action is the reference that loop tracked. Otherwise (no robot following) the
action is the newest due frame, held.

Building the source binds its socket (a port in use fails here) and waits up to
`first_frame_timeout_s` (default 10 s) for the first accepted frame; without one it says so in one
line. `lerobot-record` builds it before it creates the dataset, so neither leaves a dataset root behind.

Importing this module registers `udp` with `collect.frame_sources`; the `lerobot_robot_omniclone` plugin
imports it, since `collect` imports nothing from `teleop`.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from omniclone import rotations as rot
from omniclone.collect.frame_sources import FrameSourceError, register_frame_source, set_live
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, NUM_JOINTS
from omniclone.motion.frame import ReferenceFrame
from omniclone.runtime.clock import monotonic_ns
from omniclone.runtime.frame_buffer import FrameBuffer
from omniclone.runtime.supervisor import SupervisorConfig
from omniclone.teleop.address import format_endpoint, parse_endpoint
from omniclone.teleop.keys import load_key
from omniclone.teleop.receiver import Receiver, ReceiverConfig
from omniclone.teleop.stream_reference import StreamReference


class UdpFrameSource:
    """The teleop receiver's newest due frame, with a standing-pose fallback once the stream goes stale."""

    def __init__(self, listen: tuple[str, int], *, key: bytes | None, buffer: int, stale_timeout_s: float) -> None:
        self.buffer = FrameBuffer(depth=buffer)
        self.receiver = Receiver(ReceiverConfig(listen=listen, key=key), self.buffer)
        self.stale_timeout_ns = int(stale_timeout_s * 1e9)
        self.stale_ticks = 0
        self._last: ReferenceFrame | None = None
        self._running = False
        self.follower = None  # teleop.stream_reference.StreamReference of the robot loop following the stream

    def open(self) -> tuple[str, int]:
        """Bind the socket and start receiving (idempotent); raises FrameSourceError when the address is taken."""
        if not self._running:
            try:
                self.receiver.open()
            except OSError as exc:
                raise FrameSourceError(f"teleop.listen: {exc}") from None
            self.receiver.start()
            self._running = True
            set_live(self, True)
        return self.receiver.address

    def wait_first_frame(self, timeout_s: float) -> None:
        """Return once a frame has been accepted; FrameSourceError after `timeout_s` without one."""
        address = format_endpoint(self.open())
        end = time.monotonic() + timeout_s
        while self.receiver.last_accepted_ns is None:
            if time.monotonic() > end:
                c = self.receiver.counters
                seen = f"; {c.datagrams} datagram(s) arrived, none accepted ({self.receiver.last_error})" if c.datagrams else ""
                self.stop()
                raise FrameSourceError(
                    f"teleop.source=udp: no frame from a sender on {address} within {timeout_s:g} s{seen}; start "
                    f"`omniclone teleop send --to {address}` first, or wait longer with --teleop.first_frame_timeout_s"
                )
            time.sleep(0.01)

    def start(self) -> None:
        self.open()

    def stop(self) -> None:
        self.receiver.stop()
        self._running = False
        set_live(self, False)
        self.follower = None

    def follow(self, ramp_s: float):
        """A reference provider for a robot loop in this process: the FIFO through the reference supervisor (`runtime.supervisor`) (with
        this source's stale timeout, the standing pose as safe hold, `ramp_s` blends); `latest` then reports what it tracks."""
        self.follower = StreamReference(self.buffer, self.receiver, SupervisorConfig(stale_timeout_s=self.stale_timeout_ns / 1e9, safe_hold="stand", ramp_s=ramp_s))
        return self.follower

    def latest(self) -> ReferenceFrame | None:
        follower = self.follower
        if follower is not None:  # a robot loop releases the frames: report what it tracks
            return follower.tracked
        now = monotonic_ns()
        tick = self.buffer.tick(now)
        if tick.current is None:
            return None
        self._last = tick.current.frame
        last_accepted = self.receiver.last_accepted_ns
        if last_accepted is not None and now - last_accepted > self.stale_timeout_ns:
            self.stale_ticks += 1
            return _standing(self._last)
        return self._last


def _standing(frame: ReferenceFrame) -> ReferenceFrame:
    """The default pose where the operator last was, heading kept, at rest."""
    return ReferenceFrame(
        time=frame.time,
        root_pos=np.asarray(frame.root_pos, dtype=np.float64).copy(),
        root_quat=rot.quat_yaw_only(np.asarray(frame.root_quat, dtype=np.float64)),
        joint_pos=DEFAULT_JOINT_POS.copy(),
        joint_vel=np.zeros(NUM_JOINTS),
        root_lin_vel=np.zeros(3),
        root_ang_vel=np.zeros(3),
    )


def _udp_source(config: Any) -> UdpFrameSource:
    try:
        listen = parse_endpoint(config.listen, what="teleop.listen")
        key = load_key(config.key_file)
    except ValueError as exc:
        raise FrameSourceError(str(exc)) from exc
    try:
        source = UdpFrameSource(listen, key=key, buffer=config.buffer, stale_timeout_s=config.stale_timeout_s)
    except ValueError as exc:  # e.g. listening off loopback without a key
        raise FrameSourceError(str(exc)) from exc
    if config.first_frame_timeout_s > 0:
        source.wait_first_frame(config.first_frame_timeout_s)
    else:
        source.open()
    return source


register_frame_source("udp", _udp_source)
