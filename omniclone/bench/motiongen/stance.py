"""Feet planted on the floor: the sole-site poses of a standing stance (width, toe-out, heading)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from omniclone import rotations as rot

from omniclone.bench.motiongen.footgeom import foot_geometry
from omniclone.bench.motiongen.targets import heading_quat


def planted_feet(T: int, centre_xy: np.ndarray, yaw: float, width: float, toe_out: float = 0.0, setback: float = 0.0):
    """(T, 2, 3) positions and (T, 2, 4) orientations of both soles flat on the floor, left then right."""
    sole_lift = -foot_geometry().sole_below_site
    fwd = np.array([np.cos(yaw), np.sin(yaw)])
    left = np.array([-np.sin(yaw), np.cos(yaw)])
    pos = np.zeros((T, 2, 3))
    quat = np.zeros((T, 2, 4))
    for side, sign in ((0, 1.0), (1, -1.0)):
        xy = np.asarray(centre_xy) + sign * 0.5 * width * left - setback * fwd
        pos[:, side] = [xy[0], xy[1], sole_lift]
        quat[:, side] = heading_quat(np.array(yaw + sign * toe_out))
    return pos, quat


@lru_cache(maxsize=1)
def toe_pivot() -> np.ndarray:
    """The sole's front contact point, in the sole-site frame (x forward), at floor level."""
    geo = foot_geometry()
    pts = geo.left_points - geo.site_pos[0]
    return pts[np.argmax(pts[:, 0])]  # a sphere centre: rolling about it keeps its floor contact in place


def rolled_sole(print_xy: np.ndarray, yaw: float, pitch: float, toe: np.ndarray, sole_lift: float):
    """Sole-site pose of a foot on its print, heel raised by `pitch` about the toe (toe stays put)."""
    q = heading_quat(np.array(yaw), np.array(pitch))
    q_flat = heading_quat(np.array(yaw))
    site_flat = np.array([*print_xy, sole_lift])
    toe_world = site_flat + rot.quat_apply(q_flat, toe)
    return toe_world - rot.quat_apply(q, toe), q
