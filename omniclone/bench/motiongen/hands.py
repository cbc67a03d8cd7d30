"""Hand tasks: waypoint sequences for both wrists (reach, lift, place, carry), eased with minimum jerk."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omniclone.bench.motiongen.curves import min_jerk


@dataclass(frozen=True)
class HandWaypoint:
    """Both wrists' positions in the body frame (x forward, y left, z world height) from `time` on."""

    time: float  # s when this pose is reached
    left: tuple[float, float, float]
    right: tuple[float, float, float]
    hold: float = 0.0  # s kept before moving on


def hand_path(waypoints: list[HandWaypoint], t: np.ndarray) -> np.ndarray:
    """(T, 2, 3) body-frame wrist positions: minimum-jerk moves between consecutive waypoints."""
    out = np.zeros((len(t), 2, 3))
    pts = [np.array([w.left, w.right], dtype=np.float64) for w in waypoints]
    out[:] = pts[0]
    for a, b, pa, pb in zip(waypoints[:-1], waypoints[1:], pts[:-1], pts[1:]):
        start = a.time + a.hold
        if b.time <= start:
            raise ValueError(f"hand waypoints overlap: {a.time}+{a.hold} s >= {b.time} s")
        s = min_jerk((t - start) / (b.time - start))[:, None, None]
        moving = t >= start
        out[moving] = (1 - s[moving]) * pa + s[moving] * pb
    return out


def to_world(body: np.ndarray, origin_xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Body-frame (x forward, y left, z height) wrist positions to the world, per frame."""
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    x, y = body[..., 0], body[..., 1]
    world = np.empty_like(body)
    world[..., 0] = origin_xy[:, None, 0] + c * x - s * y
    world[..., 1] = origin_xy[:, None, 1] + s * x + c * y
    world[..., 2] = body[..., 2]
    return world
