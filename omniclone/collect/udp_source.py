"""`--teleop.source=udp`: the operator's reference frames from OmniClone's teleop UDP receiver.

Frames arrive from `omniclone teleop send` (a live retargeter, a BVH or a motion file) in the teleop
wire format, are checked (size, version, ranges, HMAC key when required, sequence), and go through the
receiver's FIFO of `buffer` frames with zero-order hold — the same path as `omniclone teleop serve`.
When no packet has been accepted for `stale_timeout_s` the source reports the default standing pose at
the operator's last heading, so a lost operator makes the robot stand rather than freeze mid-motion.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from omniclone import rotations as rot
from omniclone.collect.frame_sources import FrameSourceError, register_frame_source
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, NUM_JOINTS
from omniclone.motion.frame import ReferenceFrame


class UdpFrameSource:
    """The teleop receiver's newest due frame, with a standing-pose fallback once the stream goes stale."""

    def __init__(self, listen: tuple[str, int], *, key: bytes | None, buffer: int, stale_timeout_s: float) -> None:
        from omniclone.teleop.buffer import FrameBuffer
        from omniclone.teleop.receiver import Receiver, ReceiverConfig

        self.buffer = FrameBuffer(depth=buffer)
        self.receiver = Receiver(ReceiverConfig(listen=listen, key=key), self.buffer)
        self.stale_timeout_ns = int(stale_timeout_s * 1e9)
        self.stale_ticks = 0
        self._last: ReferenceFrame | None = None

    def start(self) -> None:
        self.receiver.open()
        self.receiver.start()

    def stop(self) -> None:
        self.receiver.stop()

    def latest(self) -> ReferenceFrame | None:
        from omniclone.teleop.clock import monotonic_ns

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
    from omniclone.teleop.address import parse_endpoint
    from omniclone.teleop.keys import load_key

    try:
        listen = parse_endpoint(config.listen, what="teleop.listen")
        key = load_key(config.key_file)
    except ValueError as exc:
        raise FrameSourceError(str(exc)) from exc
    try:
        return UdpFrameSource(listen, key=key, buffer=config.buffer, stale_timeout_s=config.stale_timeout_s)
    except ValueError as exc:  # e.g. listening off loopback without a key
        raise FrameSourceError(str(exc)) from exc


register_frame_source("udp", _udp_source)
