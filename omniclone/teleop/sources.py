"""What a sender sends: reference sources behind one small interface.

`motion` plays any motion file (`load_motion`) in real time; `bvh` retargets a human BVH clip
frame by frame as if it were live; `stream` retargets a live body-pose stream
(`omniclone.retarget.body_stream`) as it arrives. The last two run `StreamingRetargeter`, which
calibrates the operator's scale on the first frame.
"""

from __future__ import annotations

import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from omniclone import rotations as rot
from omniclone.motion.clip import MotionClip
from omniclone.motion.frame import ReferenceFrame
from omniclone.retarget import BodyStreamError, StreamingRetargeter, decode_body_pose, load_human_motion
from omniclone.teleop.address import family_of
from omniclone.runtime.clock import monotonic_ns

SOURCES: tuple[str, ...] = ("motion", "bvh", "stream")


@dataclass
class SourcedFrame:
    frame: ReferenceFrame
    capture_ns: int  # when the mocap sample was taken (monotonic)
    retargeted_ns: int  # when the robot reference was ready


class ReferenceSource(Protocol):
    description: str
    finished: bool  # True once the source has nothing more to send

    def next_frame(self, now_ns: int) -> SourcedFrame | None:
        """The frame for the tick at `now_ns`, or None when there is nothing new this tick."""
        ...

    def close(self) -> None: ...


class MotionSource:
    """A G1 motion clip played in real time at the sending rate; looping continues from where each pass ended.

    Everything a frame carries (velocities, body poses by FK) is computed once up front, and a new
    pass is a rigid move of those arrays, so sending never stalls on computation mid-stream.
    """

    def __init__(self, clip: MotionClip, rate_hz: float, *, loop: bool = False, with_bodies: bool = True) -> None:
        if clip.num_frames < 2 and loop:
            raise ValueError(f"motion {clip.name!r}: a clip of {clip.num_frames} frame cannot loop")
        base = clip.resample(rate_hz)
        self.fps = base.fps
        self.loop = loop
        self.with_bodies = with_bodies
        self._base = {
            "root_pos": base.root_pos, "root_quat": base.root_quat, "joint_pos": base.joint_pos, "joint_vel": base.joint_vel,
            "root_lin_vel": base.root_lin_vel, "root_ang_vel": base.root_ang_vel,
        }
        if with_bodies:
            self._base.update(body_pos=base.body_pos, body_quat=base.body_quat)
        self._pass = self._base
        self.index = 0
        self.frames_sent = 0
        self.finished = False
        self.description = f"motion {clip.name or clip.source} ({base.num_frames} frames at {rate_hz:g} Hz{', looping' if loop else ''})"

    @classmethod
    def from_file(cls, path: str | Path, rate_hz: float, **kwargs) -> "MotionSource":
        from omniclone.motion.io import load_motion

        return cls(load_motion(path), rate_hz, **kwargs)

    def _next_pass(self) -> dict[str, np.ndarray]:
        """The clip again, turned and moved to start at the last frame's place and heading (its first frame, that pose, dropped)."""
        last, base = self._pass, self._base
        q = rot.yaw_to_quat(np.array(rot.quat_yaw(last["root_quat"][-1]) - rot.quat_yaw(base["root_quat"][0])))
        offset = last["root_pos"][-1] - rot.quat_apply(q, base["root_pos"][0])
        offset[2] = 0.0
        n = len(base["root_pos"])
        qn = np.broadcast_to(q, (n, 4))
        out = {
            "root_pos": rot.quat_apply(qn, base["root_pos"]) + offset,
            "root_quat": rot.quat_mul(qn, base["root_quat"]),
            "joint_pos": base["joint_pos"],
            "joint_vel": base["joint_vel"],
            "root_lin_vel": rot.quat_apply(qn, base["root_lin_vel"]),
            "root_ang_vel": rot.quat_apply(qn, base["root_ang_vel"]),
        }
        if self.with_bodies:
            qb = np.broadcast_to(q, base["body_pos"].shape[:2] + (4,))
            out["body_pos"] = rot.quat_apply(qb, base["body_pos"]) + offset
            out["body_quat"] = rot.quat_mul(qb, base["body_quat"])
        return {k: v[1:] for k, v in out.items()}

    def next_frame(self, now_ns: int) -> SourcedFrame | None:
        if self.index >= len(self._pass["joint_pos"]):
            if not self.loop:
                self.finished = True
                return None
            self._pass = self._next_pass()
            self.index = 0
        a, i = self._pass, self.index
        frame = ReferenceFrame(
            time=self.frames_sent / self.fps,
            root_pos=a["root_pos"][i].copy(),
            root_quat=a["root_quat"][i].copy(),
            joint_pos=a["joint_pos"][i].copy(),
            joint_vel=a["joint_vel"][i].copy(),
            root_lin_vel=a["root_lin_vel"][i].copy(),
            root_ang_vel=a["root_ang_vel"][i].copy(),
            body_pos=a["body_pos"][i].copy() if self.with_bodies else None,
            body_quat=a["body_quat"][i].copy() if self.with_bodies else None,
        )
        self.index += 1
        self.frames_sent += 1
        return SourcedFrame(frame, now_ns, monotonic_ns())

    def close(self) -> None:
        pass


class BvhSource:
    """A human BVH clip replayed in real time, each frame retargeted live onto the G1 as a mocap stream would be."""

    def __init__(self, path: str | Path, rate_hz: float, *, loop: bool = False) -> None:
        self.human = load_human_motion(path)
        self.positions = np.asarray(self.human.positions, dtype=np.float64)
        self.fps = float(self.human.fps)
        self.rate_hz = rate_hz
        self.loop = loop
        self.retargeter = StreamingRetargeter(self.human.joint_names, skeleton=self.human.skeleton)
        self.tick = 0
        self.finished = False
        self.description = f"BVH {Path(path).name} ({len(self.positions)} frames at {self.fps:g} fps, retargeted live)"

    def _human_at(self, t: float) -> np.ndarray:
        x = t * self.fps
        lo = int(np.floor(x))
        w = x - lo
        hi = min(lo + 1, len(self.positions) - 1)
        return (1.0 - w) * self.positions[lo] + w * self.positions[hi]

    def next_frame(self, now_ns: int) -> SourcedFrame | None:
        duration = (len(self.positions) - 1) / self.fps
        t = self.tick / self.rate_hz
        if t > duration:
            if not self.loop:
                self.finished = True
                return None
            t %= duration
        self.tick += 1
        frame = self.retargeter.push(self._human_at(t), self.tick / self.rate_hz)
        return SourcedFrame(frame, now_ns, monotonic_ns())

    def close(self) -> None:
        pass


class BodyStreamSource:
    """Live body poses arriving over UDP (omniclone.retarget.body_stream format), retargeted as they come.

    Each tick takes the newest sample received since the last one (older ones are superseded);
    a tick with no new sample sends nothing, so a stopped mocap makes the robot go to its safe hold.
    The capture instant is the sample's arrival at this sender.
    """

    def __init__(self, listen: tuple[str, int], rate_hz: float) -> None:
        self.rate_hz = rate_hz
        self.retargeter: StreamingRetargeter | None = None
        self.sock = socket.socket(family_of(listen[0]), socket.SOCK_DGRAM)
        self.sock.bind(listen)
        self.sock.setblocking(False)
        self.finished = False
        self.received = 0
        self.rejected = 0
        self.description = f"body-pose stream on {listen[0]}:{self.sock.getsockname()[1]} (retargeted live)"

    def next_frame(self, now_ns: int) -> SourcedFrame | None:
        newest, arrived = None, 0
        while True:
            try:
                data = self.sock.recv(65535)
            except BlockingIOError:
                break
            arrived = monotonic_ns()
            try:
                newest = decode_body_pose(data)
                self.received += 1
            except BodyStreamError:
                self.rejected += 1
        if newest is None:
            return None
        if self.retargeter is None:
            self.retargeter = StreamingRetargeter(newest.joint_names)
        frame = self.retargeter.push(newest.to_human_frame(), float(newest.timestamp))
        return SourcedFrame(frame, arrived, monotonic_ns())

    def close(self) -> None:
        self.sock.close()


def open_source(kind: str, input: str, rate_hz: float, *, loop: bool = False, with_bodies: bool = True) -> ReferenceSource:
    """The source `kind` (motion, bvh, stream; any case) reading `input` (a file, or HOST:PORT for stream)."""
    kind = kind.lower()
    if kind == "motion":
        return MotionSource.from_file(input, rate_hz, loop=loop, with_bodies=with_bodies)
    if kind == "bvh":
        return BvhSource(input, rate_hz, loop=loop)
    if kind == "stream":
        from omniclone.teleop.address import parse_endpoint

        return BodyStreamSource(parse_endpoint(input, what="--input"), rate_hz)
    raise ValueError(f"source {kind!r}: expected one of {SOURCES}")
