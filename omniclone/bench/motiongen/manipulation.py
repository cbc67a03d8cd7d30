"""Standing manipulation: reaching, lifting and placing with one or both hands at given heights.

The feet stay planted; the pelvis lowers and the torso leans and turns towards low or lateral
targets, the centre of mass is kept over the feet, and the wrists follow minimum-jerk moves between
waypoints (holding at each, as when grasping or releasing).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from omniclone.bench.motiongen.hands import HandWaypoint, hand_path, to_world
from omniclone.bench.motiongen.stance import planted_feet
from omniclone.bench.motiongen.targets import MotionTargets, heading_quat

STAND_HEIGHT = 0.74
LOWEST_PELVIS = 0.62  # standing work stays well clear of a squat


@dataclass(frozen=True)
class ManipulationParams:
    waypoints: tuple[HandWaypoint, ...]
    width: float = 0.26
    yaw: float = 0.0
    crouch_gain: float = 0.6  # m of pelvis drop per m the lower hand sits below `crouch_below`
    crouch_below: float = 0.75
    lean_gain: float = 0.9  # rad of torso pitch per m the lower hand sits below `lean_below`
    lean_below: float = 0.95
    max_lean: float = 0.5
    twist_gain: float = 0.8  # rad of torso yaw per m of lateral hand offset beyond the shoulders
    meta: dict = field(default_factory=dict)


def body_posture_for_hands(body_hands: np.ndarray, p: ManipulationParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pelvis height, torso pitch and torso yaw (T,) that make the wrists' targets comfortable."""
    low = body_hands[..., 2].min(axis=1)
    pelvis_z = np.clip(STAND_HEIGHT - p.crouch_gain * np.maximum(p.crouch_below - low, 0.0), LOWEST_PELVIS, STAND_HEIGHT)
    pitch = np.clip(p.lean_gain * (p.lean_below - low), 0.0, p.max_lean)
    centre_y = body_hands[..., 1].mean(axis=1)
    twist = np.clip(p.twist_gain * centre_y, -0.6, 0.6)
    return pelvis_z, pitch, twist


def manipulation_targets(p: ManipulationParams, duration: float, fps: float, name: str = "") -> MotionTargets:
    T = int(round(duration * fps)) + 1
    t = np.arange(T) / fps
    body = hand_path(list(p.waypoints), t)
    pelvis_z, pitch, twist = body_posture_for_hands(body, p)
    yaw = np.full(T, p.yaw)
    foot_pos, foot_quat = planted_feet(T, np.zeros(2), p.yaw, p.width)
    root_pos = np.column_stack([np.zeros(T), np.zeros(T), pelvis_z])
    root_quat = heading_quat(yaw + 0.3 * twist, 0.3 * pitch)
    torso_quat = heading_quat(yaw + twist, pitch)
    hands = to_world(body, np.zeros((T, 2)), yaw)
    return MotionTargets(fps, root_pos, root_quat, foot_pos, foot_quat, torso_quat=torso_quat, hand_pos=hands, balance=True, name=name, meta=dict(p.meta))
