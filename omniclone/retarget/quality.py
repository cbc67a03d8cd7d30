"""Physical plausibility of a G1 motion: feet against the floor, foot sliding, joint jumps, joint limits;
and how a retargeted motion follows its human: root speed outliers, pelvis height, joints at their speed bound.

`motion_quality` judges the robot motion alone (no human labels): a sole sphere within `contact_height`
of the floor is in stance, and its own horizontal speed there is sliding. `follow_quality` compares a
`RetargetResult` with the scaled human it chased.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.bodies import FOOT_INDICES
from omniclone.embodiment.g1 import JOINT_NAMES, joint_limits
from omniclone.motion.clip import MotionClip
from omniclone.retarget.feet import sole_geometry

if TYPE_CHECKING:
    from omniclone.retarget.retargeter import RetargetResult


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


def speed_outliers(positions: np.ndarray, fps: float, *, limit: float = 2.0, step_fps: float = 30.0) -> int:
    """How many steps between consecutive `step_fps` frames move a point (T, 3), sampled at `fps`, faster than `limit` m/s."""
    positions = np.asarray(positions, dtype=np.float64)
    if len(positions) < 2:
        return 0
    t = np.arange(len(positions)) / fps
    at = np.arange(int(np.floor(t[-1] * step_fps + 1e-9)) + 1) / step_fps
    coarse = np.stack([np.interp(at, t, positions[:, k]) for k in range(positions.shape[1])], axis=1)
    return int((np.linalg.norm(np.diff(coarse, axis=0), axis=1) * step_fps > limit).sum())


@dataclass(frozen=True)
class FollowQuality:
    """How a retargeted motion follows its human (robot pelvis = the G1's root link)."""

    root_outliers: int  # 30 Hz root steps faster than `outlier_speed`
    human_hip_outliers: int  # the same count for the human's own mid-hip (unscaled)
    outlier_speed: float  # m/s
    largest_root_step: float  # m between consecutive 30 Hz frames
    pelvis_sunk: float  # m, deepest the robot pelvis goes below the scaled human's while both human feet are down
    pelvis_sunk_frames: int  # frames of those deeper than `sunk_tolerance`
    sunk_tolerance: float  # m
    pelvis_height_error: float  # m, mean |robot pelvis height - scaled human pelvis height|
    bound_active_fraction: float  # share of frames in which some joint moves at its speed bound
    root_path: float  # m the robot root travels horizontally
    human_hip_path: float  # m the human's mid-hip travels horizontally

    def as_dict(self) -> dict:
        return asdict(self)


def follow_quality(result: "RetargetResult", *, outlier_speed: float = 2.0, sunk_tolerance: float = 0.15,
                   step_fps: float = 30.0) -> FollowQuality:
    """Root speed outliers (against the human hips'), the pelvis height against the scaled human's, bound activity."""
    clip = result.clip
    pelvis = clip.root_pos
    target = result.targets["pelvis"]
    both_down = (result.contact > 0.5).all(axis=1)
    below = target[:, 2] - pelvis[:, 2]
    sunk = below[both_down]
    coarse = np.diff(clip.resample(step_fps).root_pos, axis=0) if clip.num_frames > 1 else np.zeros((1, 3))
    return FollowQuality(
        root_outliers=speed_outliers(pelvis, clip.fps, limit=outlier_speed, step_fps=step_fps),
        human_hip_outliers=speed_outliers(result.human_hips, clip.fps, limit=outlier_speed, step_fps=step_fps),
        outlier_speed=outlier_speed,
        largest_root_step=float(np.linalg.norm(coarse, axis=1).max()),
        pelvis_sunk=float(sunk.max()) if sunk.size else 0.0,
        pelvis_sunk_frames=int((sunk > sunk_tolerance).sum()),
        sunk_tolerance=sunk_tolerance,
        pelvis_height_error=float(np.abs(below).mean()),
        bound_active_fraction=float(result.bound_active().mean()),
        root_path=float(np.linalg.norm(np.diff(pelvis[:, :2], axis=0), axis=1).sum()),
        human_hip_path=float(np.linalg.norm(np.diff(result.human_hips[:, :2], axis=0), axis=1).sum()),
    )
