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


def rolled_sole(print_xy: np.ndarray, yaw, pitch, toe: np.ndarray, sole_lift: float):
    """Sole-site poses of feet on their prints (..., 2), heel raised by `pitch` about the toe (toe stays put).

    Arrays broadcast: prints (..., 2), yaw and pitch (...,); returns positions (..., 3), quaternions (..., 4).
    """
    yaw = np.asarray(yaw, dtype=np.float64)
    pitch = np.broadcast_to(np.asarray(pitch, dtype=np.float64), yaw.shape)
    q = heading_quat(yaw, pitch)
    q_flat = heading_quat(yaw)
    print_xy = np.asarray(print_xy, dtype=np.float64)
    site_flat = np.concatenate([print_xy, np.full(print_xy.shape[:-1] + (1,), sole_lift)], axis=-1)
    toes = np.broadcast_to(toe, yaw.shape + (3,))
    toe_world = site_flat + rot.quat_apply(q_flat, toes)
    return toe_world - rot.quat_apply(q, toes), q
