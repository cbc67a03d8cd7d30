"""Squats: stand, descend to a given pelvis height, hold, rise; feet planted, CoM kept over the feet."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omniclone.bench.motiongen.curves import Profile
from omniclone.bench.motiongen.stance import planted_feet
from omniclone.bench.motiongen.targets import MotionTargets, heading_quat
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, JOINT_INDEX


@dataclass(frozen=True)
class SquatParams:
    depth: float  # pelvis height at the bottom (m): the stratum's statistic
    stand_height: float = 0.74
    width: float = 0.30  # m between the soles
    toe_out: float = 0.2  # rad each foot turns out
    lead_in: float = 0.3  # s standing before the descent
    descent: float = 1.0  # s
    hold: float = 0.3  # s at the bottom
    ascent: float = 0.9  # s
    reps: int = 1
    pelvis_pitch: float = 0.5  # rad forward tilt at the bottom
    torso_pitch: float = 0.35  # rad forward lean of the torso at the bottom
    arm_raise: float = 1.2  # rad the arms swing forward at the bottom (counterbalance)
    yaw: float = 0.0


def squat_targets(p: SquatParams, duration: float, fps: float, name: str = "") -> MotionTargets:
    T = int(round(duration * fps)) + 1
    t = np.arange(T) / fps
    z = Profile(0.0, p.stand_height).hold(p.lead_in)
    for _ in range(p.reps):
        z.to(p.depth, p.descent).hold(p.hold).to(p.stand_height, p.ascent)
    root_z = z(t)
    depth = np.clip((p.stand_height - root_z) / max(p.stand_height - p.depth, 1e-6), 0.0, 1.0)
    foot_pos, foot_quat = planted_feet(T, np.zeros(2), p.yaw, p.width, p.toe_out)
    root_pos = np.column_stack([np.zeros(T), np.zeros(T), root_z])
    root_quat = heading_quat(np.full(T, p.yaw), p.pelvis_pitch * depth)
    torso_quat = heading_quat(np.full(T, p.yaw), p.torso_pitch * depth)
    posture = np.tile(DEFAULT_JOINT_POS, (T, 1))
    for side in ("left", "right"):
        j = JOINT_INDEX[f"{side}_shoulder_pitch_joint"]
        posture[:, j] = DEFAULT_JOINT_POS[j] - p.arm_raise * depth
    return MotionTargets(fps, root_pos, root_quat, foot_pos, foot_quat, torso_quat=torso_quat, posture=posture, balance=True, name=name)
