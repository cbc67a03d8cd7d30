"""Kinematic playback: a motion clip posed frame by frame in the MuJoCo scene (no physics) and rendered to mp4."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from omniclone.embodiment import head as H
from omniclone.motion.clip import MotionClip
from omniclone.sim.g1sim import G1Sim
from omniclone.sim.video import VideoWriter


@dataclass(frozen=True)
class RenderSummary:
    path: Path
    frames: int
    fps: float
    width: int
    height: int
    camera: str


def render_clip(
    clip: MotionClip,
    out: str | Path,
    *,
    fps: float = 30.0,
    camera: str = H.TRACKING_CAMERA_NAME,
    width: int = 640,
    height: int = 480,
    sim: G1Sim | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> RenderSummary:
    """Pose the robot at every frame of `clip` (resampled to `fps`) and write the rendered frames to `out`."""
    playback = clip.resample(fps)
    own_sim = sim is None
    sim = sim or G1Sim()
    try:
        with VideoWriter(out, fps) as video:
            for i in range(playback.num_frames):
                sim.set_kinematic(playback.root_pos[i], playback.root_quat[i], playback.joint_pos[i])
                video.write(sim.render(camera, height, width))
                if progress:
                    progress(i + 1, playback.num_frames)
    finally:
        if own_sim:
            sim.close()
    return RenderSummary(Path(out), playback.num_frames, fps, width, height, camera)

