"""Summary statistics of a motion clip: what `omniclone motion info` prints and stratification reads."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from omniclone.embodiment.bodies import FOOT_INDICES, HAND_INDICES
from omniclone.motion.clip import MotionClip
from omniclone.motion.validate import joint_limit_report


@dataclass(frozen=True)
class MotionStats:
    name: str
    frames: int
    fps: float
    duration_s: float
    root_speed_mean: float  # horizontal, m/s
    root_speed_max: float
    root_height_min: float
    root_height_mean: float
    root_height_max: float
    hand_height_mean: float  # mean over both wrist-yaw links
    foot_height_min: float
    yaw_rate_mean_abs: float  # rad/s
    joint_speed_max: float  # rad/s
    joints_outside_limits: dict[str, int]

    def as_dict(self) -> dict:
        return asdict(self)


def motion_stats(clip: MotionClip) -> MotionStats:
    speed = np.linalg.norm(clip.root_lin_vel[:, :2], axis=1)
    height = clip.root_pos[:, 2]
    hands = clip.body_pos[:, HAND_INDICES, 2]
    feet = clip.body_pos[:, FOOT_INDICES, 2]
    return MotionStats(
        name=clip.name,
        frames=clip.num_frames,
        fps=clip.fps,
        duration_s=clip.duration,
        root_speed_mean=float(speed.mean()),
        root_speed_max=float(speed.max()),
        root_height_min=float(height.min()),
        root_height_mean=float(height.mean()),
        root_height_max=float(height.max()),
        hand_height_mean=float(hands.mean()),
        foot_height_min=float(feet.min()),
        yaw_rate_mean_abs=float(np.abs(clip.root_ang_vel[:, 2]).mean()),
        joint_speed_max=float(np.abs(clip.joint_vel).max()),
        joints_outside_limits=joint_limit_report(clip.joint_pos).frames_outside,
    )


def format_stats(stats: MotionStats) -> str:
    lines = [
        f"{stats.name}: {stats.frames} frames at {stats.fps:g} fps ({stats.duration_s:.2f} s)",
        f"  root speed      mean {stats.root_speed_mean:.2f} m/s, max {stats.root_speed_max:.2f} m/s",
        f"  root height     min {stats.root_height_min:.3f}, mean {stats.root_height_mean:.3f}, max {stats.root_height_max:.3f} m",
        f"  hand height     mean {stats.hand_height_mean:.3f} m;  lowest ankle link {stats.foot_height_min:.3f} m",
        f"  yaw rate        mean |wz| {stats.yaw_rate_mean_abs:.2f} rad/s;  fastest joint {stats.joint_speed_max:.2f} rad/s",
    ]
    if stats.joints_outside_limits:
        worst = ", ".join(f"{j} ({n} frames)" for j, n in sorted(stats.joints_outside_limits.items(), key=lambda kv: -kv[1]))
        lines.append(f"  joint limits    violated by {worst}")
    else:
        lines.append("  joint limits    all joints within limits")
    return "\n".join(lines)


def longest_run(mask: np.ndarray) -> int:
    """Length of the longest run of consecutive True values (e.g. airborne frames of a jump)."""
    best = run = 0
    for value in mask:
        run = run + 1 if value else 0
        best = max(best, run)
    return best
