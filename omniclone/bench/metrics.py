"""OmniBench metrics, exactly as DESIGN.md defines them.

Per frame: the mean position error over the 14 tracked bodies, in the world frame (global) and with
the reference re-anchored to the robot's root position and heading (root-relative); the mean linear
velocity error over the same bodies. An episode fails at the first frame whose global error exceeds
0.5 m (PHC / ProtoMotions), or where the anchor's height error exceeds 0.25 m (BeyondMimic's
termination; reported separately as a fall). MPJPE is the mean over tracked bodies and frames of an
episode, first frame excluded, averaged over successful episodes; SR = successful / all, per stratum.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.bodies import ANCHOR_INDEX, TRACKED_BODY_INDICES

FAILURE_POSITION_ERROR = 0.5  # m, mean over tracked bodies, world frame
FALL_ANCHOR_HEIGHT_ERROR = 0.25  # m


@dataclass(frozen=True)
class FrameErrors:
    """Errors of one frame (m, m/s)."""

    global_error: float
    root_relative_error: float
    velocity_error: float
    anchor_height_error: float


def frame_errors(
    robot_body_pos: np.ndarray,
    robot_body_vel: np.ndarray,
    robot_root_pos: np.ndarray,
    robot_root_quat: np.ndarray,
    ref_body_pos: np.ndarray,
    ref_body_vel: np.ndarray,
    ref_root_pos: np.ndarray,
    ref_root_quat: np.ndarray,
) -> FrameErrors:
    """Errors between the robot's and the reference's bodies (30, 3) at one instant."""
    idx = TRACKED_BODY_INDICES
    robot = robot_body_pos[idx]
    ref = ref_body_pos[idx]
    global_error = float(np.linalg.norm(robot - ref, axis=1).mean())
    # re-anchor: rotate the reference about its root by the heading difference, put its root on the robot's
    dyaw = rot.quat_mul(rot.quat_yaw_only(robot_root_quat), rot.quat_conj(rot.quat_yaw_only(ref_root_quat)))
    anchored = rot.quat_apply(np.broadcast_to(dyaw, (len(idx), 4)), ref - ref_root_pos) + robot_root_pos
    root_relative = float(np.linalg.norm(robot - anchored, axis=1).mean())
    velocity = float(np.linalg.norm(robot_body_vel[idx] - ref_body_vel[idx], axis=1).mean())
    anchor = float(abs(robot_body_pos[ANCHOR_INDEX, 2] - ref_body_pos[ANCHOR_INDEX, 2]))
    return FrameErrors(global_error, root_relative, velocity, anchor)


@dataclass
class EpisodeResult:
    """One policy tracking one clip."""

    policy: str
    clip: str
    stratum: str
    frames: int  # reference frames at the policy rate (the first is the start state)
    frames_tracked: int  # frames evaluated before success or failure (first frame excluded)
    success: bool
    fell: bool
    failure_frame: int | None
    mpjpe_global_mm: float  # over the frames tracked
    mpjpe_root_mm: float
    velocity_error: float  # m/s
    wall_s: float = 0.0

    def as_dict(self) -> dict:
        return asdict(self)


class EpisodeScorer:
    """Accumulates frame errors and applies the failure rule; frame 0 (the start state) is not scored."""

    def __init__(self) -> None:
        self._g: list[float] = []
        self._r: list[float] = []
        self._v: list[float] = []
        self.failed_at: int | None = None
        self.fell = False

    def add(self, frame: int, e: FrameErrors) -> bool:
        """Score frame `frame`; returns False once the episode has failed."""
        self._g.append(e.global_error)
        self._r.append(e.root_relative_error)
        self._v.append(e.velocity_error)
        if e.anchor_height_error > FALL_ANCHOR_HEIGHT_ERROR:
            self.failed_at, self.fell = frame, True
        elif e.global_error > FAILURE_POSITION_ERROR:
            self.failed_at = frame
        return self.failed_at is None

    def result(self, policy: str, clip: str, stratum: str, frames: int, wall_s: float = 0.0) -> EpisodeResult:
        mean = lambda x: float(np.mean(x)) if x else float("nan")  # noqa: E731
        return EpisodeResult(
            policy=policy,
            clip=clip,
            stratum=stratum,
            frames=frames,
            frames_tracked=len(self._g),
            success=self.failed_at is None,
            fell=self.fell,
            failure_frame=self.failed_at,
            mpjpe_global_mm=1000.0 * mean(self._g),
            mpjpe_root_mm=1000.0 * mean(self._r),
            velocity_error=mean(self._v),
            wall_s=wall_s,
        )


@dataclass
class StratumScore:
    episodes: int
    successes: int
    falls: int
    sr: float  # successful / all
    mpjpe_global_mm: float | None  # over successful episodes
    mpjpe_root_mm: float | None
    velocity_error: float | None

    def as_dict(self) -> dict:
        return asdict(self)


def aggregate(results: list[EpisodeResult]) -> StratumScore:
    ok = [r for r in results if r.success]
    mean = lambda xs: float(np.mean(xs)) if xs else None  # noqa: E731
    n = len(results)
    return StratumScore(
        episodes=n,
        successes=len(ok),
        falls=sum(r.fell for r in results),
        sr=len(ok) / n if n else float("nan"),
        mpjpe_global_mm=mean([r.mpjpe_global_mm for r in ok]),
        mpjpe_root_mm=mean([r.mpjpe_root_mm for r in ok]),
        velocity_error=mean([r.velocity_error for r in ok]),
    )
