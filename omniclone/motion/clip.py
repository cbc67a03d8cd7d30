"""`MotionClip`: a G1 reference motion (root pose + 29 joint angles per frame) and what follows from it.

Stored: fps, root position, root orientation (w x y z), joint positions (SDK order).
Derived on demand and cached, all vectorised over frames: joint velocities, root and
body velocities, body positions/orientations by forward kinematics.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.bodies import body_indices
from omniclone.embodiment.g1 import NUM_JOINTS
from omniclone.embodiment.joint_maps import MIRROR_JOINT_PARTNER, MIRROR_JOINT_SIGN
from omniclone.embodiment.kinematics import g1_kinematics
from omniclone.motion.frame import ReferenceFrame


@dataclass(eq=False)
class MotionClip:
    """A reference motion for the G1 at a fixed frame rate."""

    fps: float
    root_pos: np.ndarray  # (T, 3) pelvis position, world frame
    root_quat: np.ndarray  # (T, 4) pelvis orientation, wxyz
    joint_pos: np.ndarray  # (T, 29) SDK order
    name: str = ""
    source: str = ""
    meta: dict[str, Any] = field(default_factory=dict)
    _cache: dict[str, np.ndarray] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        self.fps = float(self.fps)
        if not np.isfinite(self.fps) or self.fps <= 0.0:
            raise ValueError(f"MotionClip {self.name!r}: fps must be a positive number, got {self.fps}")
        self.root_pos = np.ascontiguousarray(self.root_pos, dtype=np.float64)
        self.root_quat = np.ascontiguousarray(self.root_quat, dtype=np.float64)
        self.joint_pos = np.ascontiguousarray(self.joint_pos, dtype=np.float64)
        T = self.joint_pos.shape[0] if self.joint_pos.ndim == 2 else -1
        expected = {"root_pos": (T, 3), "root_quat": (T, 4), "joint_pos": (T, NUM_JOINTS)}
        for key, shape in expected.items():
            if getattr(self, key).shape != shape or T < 1:
                raise ValueError(
                    f"MotionClip {self.name!r}: {key} has shape {getattr(self, key).shape}, expected {shape} with T >= 1"
                )
        for key in expected:
            if not np.all(np.isfinite(getattr(self, key))):
                raise ValueError(f"MotionClip {self.name!r}: {key} holds NaN or inf")
        self.root_quat = rot.quat_continuous(rot.quat_normalize(self.root_quat))

    # -- size and time ----------------------------------------------------------------------------

    @property
    def num_frames(self) -> int:
        return int(self.joint_pos.shape[0])

    def __len__(self) -> int:
        return self.num_frames

    @property
    def dt(self) -> float:
        return 1.0 / self.fps

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return (self.num_frames - 1) / self.fps

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.num_frames) / self.fps

    # -- derived quantities -------------------------------------------------------------------------

    def _cached(self, key: str, compute) -> np.ndarray:
        if key not in self._cache:
            value = compute()
            value.setflags(write=False)
            self._cache[key] = value
        return self._cache[key]

    def _gradient(self, x: np.ndarray) -> np.ndarray:
        if self.num_frames < 2:
            return np.zeros_like(x)
        return np.gradient(x, self.dt, axis=0)

    @property
    def joint_vel(self) -> np.ndarray:
        """(T, 29) rad/s, central differences."""
        return self._cached("joint_vel", lambda: self._gradient(self.joint_pos))

    @property
    def root_lin_vel(self) -> np.ndarray:
        """(T, 3) m/s, world frame."""
        return self._cached("root_lin_vel", lambda: self._gradient(self.root_pos))

    @property
    def root_ang_vel(self) -> np.ndarray:
        """(T, 3) rad/s, world frame."""
        return self._cached("root_ang_vel", lambda: rot.angular_velocity_world(self.root_quat, self.dt))

    def _fk(self) -> None:
        pos, quat = g1_kinematics().fk(self.root_pos, self.root_quat, self.joint_pos)
        for key, value in (("body_pos", pos), ("body_quat", quat)):
            value.setflags(write=False)
            self._cache[key] = value

    @property
    def body_pos(self) -> np.ndarray:
        """(T, 30, 3) link positions in BODY_NAMES order, world frame."""
        if "body_pos" not in self._cache:
            self._fk()
        return self._cache["body_pos"]

    @property
    def body_quat(self) -> np.ndarray:
        """(T, 30, 4) link orientations, wxyz."""
        if "body_quat" not in self._cache:
            self._fk()
        return self._cache["body_quat"]

    @property
    def body_lin_vel(self) -> np.ndarray:
        """(T, 30, 3) link-origin linear velocities, world frame."""
        return self._cached("body_lin_vel", lambda: self._gradient(self.body_pos))

    @property
    def body_ang_vel(self) -> np.ndarray:
        """(T, 30, 3) link angular velocities, world frame."""
        return self._cached("body_ang_vel", lambda: rot.angular_velocity_world(self.body_quat, self.dt))

    def body_states(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(positions, orientations, linear velocities, angular velocities) of all 30 links."""
        return self.body_pos, self.body_quat, self.body_lin_vel, self.body_ang_vel

    def body_positions(self, names: tuple[str, ...] | list[str]) -> np.ndarray:
        """(T, n, 3) positions of the named links."""
        return self.body_pos[:, body_indices(names)]

    # -- frames -------------------------------------------------------------------------------------

    def frame(self, index: int, *, with_bodies: bool = True) -> ReferenceFrame:
        """The reference at frame `index` (negative indices count from the end)."""
        i = range(self.num_frames)[index]
        bodies = {}
        if with_bodies:
            bodies = dict(
                body_pos=self.body_pos[i].copy(),
                body_quat=self.body_quat[i].copy(),
                body_lin_vel=self.body_lin_vel[i].copy(),
                body_ang_vel=self.body_ang_vel[i].copy(),
            )
        return ReferenceFrame(
            time=i / self.fps,
            root_pos=self.root_pos[i].copy(),
            root_quat=self.root_quat[i].copy(),
            joint_pos=self.joint_pos[i].copy(),
            joint_vel=self.joint_vel[i].copy(),
            root_lin_vel=self.root_lin_vel[i].copy(),
            root_ang_vel=self.root_ang_vel[i].copy(),
            **bodies,
        )

    def frame_at(self, t: float, *, with_bodies: bool = False) -> ReferenceFrame:
        """The reference interpolated at time t (clamped to the clip), as a stream would deliver it."""
        single = self.resample_at(np.array([t]))
        frame = single.frame(0, with_bodies=with_bodies)
        x = np.clip(t * self.fps, 0.0, self.num_frames - 1)
        lo = int(np.floor(x))
        hi = min(lo + 1, self.num_frames - 1)
        w = x - lo
        frame.joint_vel = (1 - w) * self.joint_vel[lo] + w * self.joint_vel[hi]
        frame.root_lin_vel = (1 - w) * self.root_lin_vel[lo] + w * self.root_lin_vel[hi]
        frame.root_ang_vel = (1 - w) * self.root_ang_vel[lo] + w * self.root_ang_vel[hi]
        frame.time = float(t)
        return frame

    # -- transformations ------------------------------------------------------------------------------

    def _derive(self, root_pos, root_quat, joint_pos, fps=None, name=None) -> "MotionClip":
        return MotionClip(
            fps=self.fps if fps is None else fps,
            root_pos=root_pos,
            root_quat=root_quat,
            joint_pos=joint_pos,
            name=self.name if name is None else name,
            source=self.source,
            meta=dict(self.meta),
        )

    def _interpolate(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Root position, root orientation and joint positions at `times` (s): linear, slerp for orientations."""
        x = np.clip(np.asarray(times, dtype=np.float64) * self.fps, 0.0, self.num_frames - 1)
        lo = np.floor(x).astype(np.int64)
        hi = np.minimum(lo + 1, self.num_frames - 1)
        w = (x - lo)[:, None]
        root_pos = (1 - w) * self.root_pos[lo] + w * self.root_pos[hi]
        joint_pos = (1 - w) * self.joint_pos[lo] + w * self.joint_pos[hi]
        root_quat = rot.quat_slerp(self.root_quat[lo], self.root_quat[hi], w[:, 0])
        return root_pos, root_quat, joint_pos

    def resample_at(self, times: np.ndarray) -> "MotionClip":
        """Values at arbitrary times (s): linear for positions and angles, slerp for orientations."""
        fps = 1.0 / float(times[1] - times[0]) if len(times) > 1 and times[1] > times[0] else self.fps
        return self._derive(*self._interpolate(times), fps=fps)

    def played_at(self, speed: float) -> "MotionClip":
        """The clip as it looks played `speed` times as fast, at the same frame rate (velocities scale with it)."""
        speed = float(speed)
        if not np.isfinite(speed) or speed <= 0:
            raise ValueError(f"played_at: speed must be positive, got {speed}")
        if abs(speed - 1.0) < 1e-12:
            return self
        n = int(np.floor(self.duration * self.fps / speed + 1e-6)) + 1
        return self._derive(*self._interpolate(np.arange(n) * speed / self.fps))

    def resample(self, fps: float) -> "MotionClip":
        """The clip at another frame rate, covering the same time span."""
        fps = float(fps)
        if not np.isfinite(fps) or fps <= 0:
            raise ValueError(f"resample: fps must be positive, got {fps}")
        if abs(fps - self.fps) < 1e-9:
            return self
        n = int(np.floor(self.duration * fps + 1e-6)) + 1
        clip = self.resample_at(np.arange(n) / fps)
        clip.fps = fps
        return clip

    def __getitem__(self, index: slice) -> "MotionClip":
        """Frames `index` (a slice with step 1) as a new clip."""
        if not isinstance(index, slice) or index.step not in (None, 1):
            raise TypeError("MotionClip supports slicing with step 1 only, e.g. clip[10:100]")
        start, stop, _ = index.indices(self.num_frames)
        if stop <= start:
            raise ValueError(f"slice {index} of a {self.num_frames}-frame clip is empty")
        return self._derive(self.root_pos[start:stop], self.root_quat[start:stop], self.joint_pos[start:stop])

    def time_slice(self, start_s: float, stop_s: float) -> "MotionClip":
        """Frames between two times (s)."""
        return self[int(round(start_s * self.fps)) : int(round(stop_s * self.fps)) + 1]

    def mirrored(self) -> "MotionClip":
        """Left/right mirror image through the world x-z plane."""
        joint_pos = self.joint_pos[:, MIRROR_JOINT_PARTNER] * MIRROR_JOINT_SIGN
        root_pos = self.root_pos * np.array([1.0, -1.0, 1.0])
        root_quat = self.root_quat * np.array([1.0, -1.0, 1.0, -1.0])
        return self._derive(root_pos, root_quat, joint_pos, name=f"{self.name}_mirrored" if self.name else "")

    def transformed(self, translation: np.ndarray, yaw: float = 0.0) -> "MotionClip":
        """The clip rotated by `yaw` about world z (around the origin), then translated."""
        q = rot.yaw_to_quat(np.array(yaw))
        root_pos = rot.quat_apply(np.broadcast_to(q, (self.num_frames, 4)), self.root_pos) + np.asarray(translation)
        root_quat = rot.quat_mul(np.broadcast_to(q, (self.num_frames, 4)), self.root_quat)
        return self._derive(root_pos, root_quat, self.joint_pos)

    def starting_at_origin(self) -> "MotionClip":
        """The clip moved so its first root position is above the origin, heading along +x."""
        return self.placed_at(0, 0.0, 0.0, 0.0)

    def placed_at(self, index: int, x: float, y: float, yaw: float) -> "MotionClip":
        """The clip turned about z and moved so that frame `index`'s root is above (x, y) with heading `yaw` (heights kept)."""
        turn = yaw - float(rot.quat_yaw(self.root_quat[index]))
        anchor = rot.quat_apply(rot.yaw_to_quat(np.array(turn)), np.array([self.root_pos[index, 0], self.root_pos[index, 1], 0.0]))
        return self.transformed(np.array([x, y, 0.0]) - anchor, turn)


def concatenate(clips: list[MotionClip], *, align: bool = True, name: str = "") -> MotionClip:
    """Clips one after another at the first clip's rate; with `align`, each continues where the last ended (xy and heading)."""
    if not clips:
        raise ValueError("concatenate: no clips given")
    fps = clips[0].fps
    parts = [clips[0]]
    for clip in clips[1:]:
        clip = clip.resample(fps)
        if align:
            prev = parts[-1]
            dyaw = float(rot.quat_yaw(prev.root_quat[-1]) - rot.quat_yaw(clip.root_quat[0]))
            turned = clip.transformed(np.zeros(3), dyaw)
            offset = prev.root_pos[-1] - turned.root_pos[0]
            offset[2] = 0.0
            clip = turned.transformed(offset)
        parts.append(clip)
    return MotionClip(
        fps=fps,
        root_pos=np.concatenate([c.root_pos for c in parts]),
        root_quat=np.concatenate([c.root_quat for c in parts]),
        joint_pos=np.concatenate([c.joint_pos for c in parts]),
        name=name or "+".join(c.name for c in clips if c.name),
        source="concatenated",
    )

