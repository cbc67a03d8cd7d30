"""Kinematic validity of a reference motion: joint limits, feet on or above the floor, no sliding in stance,
joint velocities within the motors' limits. Every generated clip must pass before it enters a suite."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from omniclone.bench.motiongen.footgeom import foot_geometry, sole_points_world
from omniclone.embodiment.g1 import JOINT_NAMES, VELOCITY_LIMIT
from omniclone.motion.clip import MotionClip
from omniclone.motion.validate import joint_limit_report

FLOOR_TOLERANCE = 0.003  # m a sole point may sink into the floor (IK residual)
CONTACT_HEIGHT = 0.005  # m: a sole point this close to the floor bears weight
SLIDE_SPEED_LIMIT = 0.05  # m/s horizontal speed of a weight-bearing sole point
VELOCITY_FRACTION = 1.0  # x the motors' velocity limits


@dataclass(frozen=True)
class ValidityReport:
    joints_outside_limits: dict[str, int]
    lowest_sole: float  # m, most negative = deepest into the floor
    max_stance_slide: float  # m/s
    max_joint_speed_ratio: float  # joint speed / motor velocity limit, worst joint
    fastest_joint: str

    @property
    def ok(self) -> bool:
        return (
            not self.joints_outside_limits
            and self.lowest_sole >= -FLOOR_TOLERANCE
            and self.max_stance_slide <= SLIDE_SPEED_LIMIT
            and self.max_joint_speed_ratio <= VELOCITY_FRACTION
        )

    def problems(self) -> list[str]:
        out = []
        if self.joints_outside_limits:
            out.append(f"joints outside limits: {self.joints_outside_limits}")
        if self.lowest_sole < -FLOOR_TOLERANCE:
            out.append(f"sole {-1000 * self.lowest_sole:.1f} mm below the floor")
        if self.max_stance_slide > SLIDE_SPEED_LIMIT:
            out.append(f"stance foot slides at {self.max_stance_slide:.3f} m/s")
        if self.max_joint_speed_ratio > VELOCITY_FRACTION:
            out.append(f"{self.fastest_joint} at {self.max_joint_speed_ratio:.2f} x its velocity limit")
        return out

    def as_dict(self) -> dict:
        return asdict(self) | {"ok": self.ok}


def check_validity(clip: MotionClip) -> ValidityReport:
    limits = joint_limit_report(clip.joint_pos, tol=1e-6)
    pts = sole_points_world(clip.body_pos, clip.body_quat)  # (T, 2, n, 3)
    radius = foot_geometry().radius
    height = pts[..., 2] - radius
    lowest = float(height.min())
    contact = height < CONTACT_HEIGHT
    both = contact[1:] & contact[:-1]
    step = np.linalg.norm(pts[1:, ..., :2] - pts[:-1, ..., :2], axis=-1) * clip.fps
    slide = float(step[both].max()) if both.any() else 0.0
    ratio = np.abs(clip.joint_vel) / VELOCITY_LIMIT
    worst = int(np.argmax(ratio.max(axis=0)))
    return ValidityReport(limits.frames_outside, lowest, slide, float(ratio.max()), JOINT_NAMES[worst])
