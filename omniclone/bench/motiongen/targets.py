"""`MotionTargets`: what a procedural motion asks of the G1 frame by frame, before IK realises it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS


@dataclass
class MotionTargets:
    """Per-frame targets (T frames at `fps`), world frame, quaternions w x y z.

    The root (pelvis) pose is prescribed; IK finds the joints that put the soles, hands and torso
    where asked. `posture` (T, 29) is what joints no task constrains settle to (arm swing, idle arms).
    `balance` asks the realiser to shift the root horizontally so the centre of mass stays over the
    feet in those frames (quasi-static phases: squats, standing manipulation, a jump's crouch);
    the shift is interpolated across the other frames (a jump's flight).
    """

    fps: float
    root_pos: np.ndarray  # (T, 3)
    root_quat: np.ndarray  # (T, 4)
    foot_pos: np.ndarray  # (T, 2, 3) sole sites (left_foot, right_foot)
    foot_quat: np.ndarray  # (T, 2, 4)
    foot_ori_weight: np.ndarray | None = None  # (T, 2) x the sole orientation weight (swing feet may tilt)
    torso_quat: np.ndarray | None = None  # (T, 4)
    hand_pos: np.ndarray | None = None  # (T, 2, 3) wrist-yaw links
    hand_weight: np.ndarray | None = None  # (T, 2) 0 = hand free (follows the posture)
    hand_quat: np.ndarray | None = None  # (T, 2, 4) wrist-yaw link orientations where a hand is driven; None: position only
    posture: np.ndarray = field(default=None)  # (T, 29)
    balance: np.ndarray | bool = False  # (T,) frames whose root is shifted over the feet, or all/none
    name: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        T = len(self.root_pos)
        if self.posture is None:
            self.posture = np.tile(DEFAULT_JOINT_POS, (T, 1))
        self.balance = np.broadcast_to(np.asarray(self.balance, dtype=bool), (T,)).copy()
        for key, shape in (("root_pos", (T, 3)), ("root_quat", (T, 4)), ("foot_pos", (T, 2, 3)), ("foot_quat", (T, 2, 4)), ("posture", (T, 29))):
            if np.shape(getattr(self, key)) != shape:
                raise ValueError(f"MotionTargets.{key}: shape {np.shape(getattr(self, key))}, expected {shape}")

    @property
    def num_frames(self) -> int:
        return len(self.root_pos)

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.num_frames) / self.fps


def heading_quat(yaw: np.ndarray, pitch: np.ndarray | float = 0.0, roll: np.ndarray | float = 0.0) -> np.ndarray:
    """Quaternions yaw (about z) then pitch (about the turned y) then roll, e.g. a leaning torso."""
    yaw = np.asarray(yaw, dtype=np.float64)
    pitch = np.broadcast_to(np.asarray(pitch, dtype=np.float64), yaw.shape)
    roll = np.broadcast_to(np.asarray(roll, dtype=np.float64), yaw.shape)
    return rot.quat_from_euler_xyz(roll, pitch, yaw)
