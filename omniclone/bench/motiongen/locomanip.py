"""Loco-manipulation: a walking gait while the hands carry, lift or reach (targets in the walking frame)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omniclone.bench.motiongen.gait import GaitParams, _path, gait_targets
from omniclone.bench.motiongen.hands import HandWaypoint, hand_path, to_world
from omniclone.bench.motiongen.targets import MotionTargets, heading_quat


@dataclass(frozen=True)
class LocoManipulationParams:
    gait: GaitParams
    waypoints: tuple[HandWaypoint, ...]
    lean_gain: float = 1.2  # rad of torso pitch per m the lower hand sits below `lean_below`
    lean_below: float = 0.8


def locomanipulation_targets(p: LocoManipulationParams, duration: float, fps: float, name: str = "") -> MotionTargets:
    tg = gait_targets(p.gait, duration, fps, name=name)
    t = tg.times
    xy, yaw = _path(p.gait, t)
    body = hand_path(list(p.waypoints), t)
    tg.hand_pos = to_world(body, xy, yaw)
    low = body[..., 2].min(axis=1)
    tg.torso_quat = heading_quat(yaw, p.gait.lean + np.clip(p.lean_gain * (p.lean_below - low), 0.0, 0.45))
    return tg
