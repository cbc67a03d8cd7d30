"""The G1's soles (from its MJCF collision capsules) and human foot contact detection.

The lowest sole point of a posed G1 decides whether a foot sinks into or floats above the floor;
the human's contact weight (foot low and slow) decides when a robot foot must stay planted.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.bodies import FOOT_GEOM_PATTERN
from omniclone.retarget.link_poses import g1_mj_model


@dataclass(frozen=True)
class SoleGeometry:
    """Sphere centres (n, 3) in the ankle-roll link frame that sweep the foot's collision capsules, and their radius."""

    centres: np.ndarray
    radius: float


@lru_cache(maxsize=1)
def sole_geometry() -> SoleGeometry:
    """The two end spheres of each foot capsule of the left foot (the right foot's are the same in its own frame)."""
    import re

    import mujoco

    from omniclone.embodiment.assets import g1_mjcf_path

    model = g1_mj_model()
    centres, radii = [], []
    for g in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if not re.match(FOOT_GEOM_PATTERN, name) or not name.startswith("left"):
            continue
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_CAPSULE:
            raise ValueError(f"{g1_mjcf_path()}: foot geom {name} is not a capsule; sole model assumes capsules")
        axis = rot.quat_apply(model.geom_quat[g], np.array([0.0, 0.0, 1.0]))
        half = model.geom_size[g][1]
        centres += [model.geom_pos[g] + half * axis, model.geom_pos[g] - half * axis]
        radii.append(model.geom_size[g][0])
    if not centres:
        raise ValueError(f"{g1_mjcf_path()}: no foot collision capsules matching {FOOT_GEOM_PATTERN}")
    return SoleGeometry(np.array(centres), float(np.max(radii)))


def lowest_sole_points(foot_pos: np.ndarray, foot_quat: np.ndarray) -> np.ndarray:
    """Height of the lowest sole point of each foot, from ankle-roll link poses (..., 2, 3) and (..., 2, 4)."""
    sole = sole_geometry()
    c = sole.centres  # (n, 3)
    # z row of each rotation matrix, then z of every sphere centre
    q = np.asarray(foot_quat)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    row_z = np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1)
    heights = foot_pos[..., 2:3] + row_z @ c.T
    return heights.min(axis=-1) - sole.radius


@dataclass(frozen=True)
class ContactThresholds:
    """A foot is planted when it is low (clearance, m) and slow (horizontal speed, m/s), both scaled to the G1."""

    clearance_full: float = 0.022
    clearance_none: float = 0.037
    speed_full: float = 0.3
    speed_none: float = 0.45


def contact_weight(clearance: float, speed: float, th: ContactThresholds = ContactThresholds()) -> float:
    """1 for a planted foot, 0 for a swinging one, linear ramps in clearance and speed in between (plain floats:
    it runs per foot point and frame, where numpy's per-call cost would dominate)."""
    low = min(1.0, max(0.0, (th.clearance_none - clearance) / (th.clearance_none - th.clearance_full)))
    slow = min(1.0, max(0.0, (th.speed_none - speed) / (th.speed_none - th.speed_full)))
    return low * slow
