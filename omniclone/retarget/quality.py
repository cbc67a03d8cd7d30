"""Physical plausibility of a G1 motion: feet against the floor, foot sliding, joint jumps, joint limits.

Judged on the robot motion alone (no human labels): a sole sphere within `contact_height` of the
floor is in stance, and its own horizontal speed there is sliding.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.bodies import FOOT_INDICES
from omniclone.embodiment.g1 import JOINT_NAMES, joint_limits
from omniclone.motion.clip import MotionClip
from omniclone.retarget.feet import sole_geometry


@dataclass(frozen=True)
class MotionQuality:
    lowest_foot_point: float  # m relative to the floor (negative: below it)
    stance_foot_speed: float  # m/s, mean horizontal speed of sole points in stance
    stance_fraction: float  # share of foot-frames with a foot in stance
    largest_joint_step: float  # rad between consecutive frames at `step_fps`
    largest_step_joint: str
    step_fps: float
    joints_outside_limits: int  # joint-frames outside the MJCF limits

    def as_dict(self) -> dict:
        return asdict(self)


def sole_points_world(clip: MotionClip) -> np.ndarray:
    """(T, 2, n, 3) world positions of the sole sphere centres of both feet (radius subtracted in z)."""
    sole = sole_geometry()
    pos = clip.body_pos[:, FOOT_INDICES]
    R = rot.quat_to_matrix(clip.body_quat[:, FOOT_INDICES])
    pts = pos[:, :, None, :] + np.einsum("tfij,nj->tfni", R, sole.centres)
    pts[..., 2] -= sole.radius
    return pts


def motion_quality(clip: MotionClip, *, contact_height: float = 0.01, step_fps: float = 30.0) -> MotionQuality:
    """The four checks of the retargeting issue for one clip."""
    pts = sole_points_world(clip)
    lowest = float(pts[..., 2].min())
    # each foot's lowest sphere is its contact point; its velocity is that material point's, frame to frame
    vel = np.gradient(pts[..., :2], clip.dt, axis=0) if clip.num_frames > 1 else np.zeros_like(pts[..., :2])
    idx = np.argmin(pts[..., 2], axis=2)  # (T, 2)
    height = np.take_along_axis(pts[..., 2], idx[..., None], axis=2)[..., 0]
    speed = np.linalg.norm(np.take_along_axis(vel, idx[..., None, None], axis=2)[:, :, 0], axis=-1)
    stance = height < contact_height
    coarse = clip.resample(step_fps)
    steps = np.abs(np.diff(coarse.joint_pos, axis=0)) if coarse.num_frames > 1 else np.zeros((1, 29))
    worst = np.unravel_index(int(np.argmax(steps)), steps.shape)
    return MotionQuality(
        lowest_foot_point=lowest,
        stance_foot_speed=float(speed[stance].mean()) if stance.any() else 0.0,
        stance_fraction=float(stance.mean()),
        largest_joint_step=float(steps.max()),
        largest_step_joint=JOINT_NAMES[int(worst[1])],
        step_fps=step_fps,
        joints_outside_limits=int(joint_limits().violations(clip.joint_pos).sum()),
    )
