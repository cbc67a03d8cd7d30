"""The G1's foot contact geometry (from the MJCF): sole points to check floor contact and sliding."""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.bodies import FOOT_GEOM_PATTERN, FOOT_INDICES, FOOT_SITES
from omniclone.embodiment.scene import SceneOptions, build_g1_model


@dataclass(frozen=True)
class FootGeometry:
    """Foot collision capsules as end-sphere centres in the ankle-roll link frame, and where the sole sites sit."""

    points: np.ndarray  # (n, 3) sphere centres, link frame (same for both feet up to the mirror)
    left_points: np.ndarray  # (n, 3)
    right_points: np.ndarray  # (n, 3)
    radius: float
    site_pos: np.ndarray  # (2, 3) left/right sole site in its link frame
    sole_below_site: float  # how far the lowest collision point sits above (+) or below (-) the site


@lru_cache(maxsize=1)
def foot_geometry() -> FootGeometry:
    model = build_g1_model(SceneOptions(with_head=False, with_floor_texture=False, visual_mesh_fraction=None))
    per_side: dict[str, list[np.ndarray]] = {"left": [], "right": []}
    radii = []
    for g in range(model.ngeom):
        match = re.match(FOOT_GEOM_PATTERN, model.geom(g).name or "")
        if not match:
            continue
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_CAPSULE:
            raise ValueError(f"foot geom {model.geom(g).name} is not a capsule; the sole model assumes capsules")
        radius, half = model.geom_size[g][:2]
        axis = rot.quat_apply(model.geom_quat[g], np.array([0.0, 0.0, 1.0]))
        centre = model.geom_pos[g]
        per_side[match.group(1)] += [centre + half * axis, centre - half * axis]
        radii.append(radius)
    if not per_side["left"] or not per_side["right"]:
        raise ValueError("the G1 model has no foot collision capsules matching FOOT_GEOM_PATTERN")
    left, right = np.array(per_side["left"]), np.array(per_side["right"])
    site_pos = np.array([model.site_pos[model.site(s).id] for s in FOOT_SITES])
    radius = float(np.max(radii))
    lowest = float(np.min(left[:, 2])) - radius
    return FootGeometry(left, left, right, radius, site_pos, lowest - float(site_pos[0, 2]))


def sole_points_world(body_pos: np.ndarray, body_quat: np.ndarray) -> np.ndarray:
    """(T, 2, n, 3) world positions of the foot sphere centres, from link poses (T, 30, 3/4)."""
    geo = foot_geometry()
    out = []
    for side, pts in enumerate((geo.left_points, geo.right_points)):
        q = body_quat[:, FOOT_INDICES[side]][:, None]
        p = body_pos[:, FOOT_INDICES[side]][:, None]
        out.append(p + rot.quat_apply(np.broadcast_to(q, q.shape[:1] + (len(pts), 4)), pts[None]))
    return np.stack(out, axis=1)


def sole_heights(body_pos: np.ndarray, body_quat: np.ndarray) -> np.ndarray:
    """(T, 2) height of the lowest point of each foot above the floor (z = 0)."""
    pts = sole_points_world(body_pos, body_quat)
    return pts[..., 2].min(axis=-1) - foot_geometry().radius
