"""Quaternion math (w x y z) written once for numpy arrays and torch tensors alike.

The observation builders run batched in torch inside the mjlab training env and on single
numpy samples in the 50 Hz controller; writing the math with operators, indexing and a
`stack` that dispatches on the array type keeps them one implementation. Leading batch
dimensions broadcast as usual.
"""

from __future__ import annotations

from typing import Any

import numpy as np

Array = Any  # np.ndarray or torch.Tensor


def is_torch(x: Array) -> bool:
    return type(x).__module__.startswith("torch")


def stack(xs: list[Array], axis: int = -1) -> Array:
    if is_torch(xs[0]):
        import torch

        return torch.stack(xs, dim=axis)
    return np.stack(xs, axis=axis)


def cat(xs: list[Array], axis: int = -1) -> Array:
    if is_torch(xs[0]):
        import torch

        return torch.cat(xs, dim=axis)
    return np.concatenate(xs, axis=axis)


def flatten_from(x: Array, start: int) -> Array:
    """Merge the dimensions from `start` (negative) to the end into one."""
    shape = tuple(x.shape)
    start = start % len(shape)
    size = 1
    for s in shape[start:]:
        size *= s
    return x.reshape(shape[:start] + (size,))


def quat_conj(q: Array) -> Array:
    return stack([q[..., 0], -q[..., 1], -q[..., 2], -q[..., 3]])


def quat_mul(a: Array, b: Array) -> Array:
    """Hamilton product a * b."""
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def _cross(u: Array, v: Array) -> Array:
    return stack(
        [
            u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1],
            u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2],
            u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0],
        ]
    )


def quat_apply(q: Array, v: Array) -> Array:
    """Rotate vectors v (…, 3) by unit quaternions q (…, 4)."""
    u = q[..., 1:]
    t = 2.0 * _cross(u, v)
    return v + q[..., :1] * t + _cross(u, t)


def quat_apply_inverse(q: Array, v: Array) -> Array:
    """Rotate vectors v by the inverse of q (world to body frame)."""
    u = -q[..., 1:]
    t = 2.0 * _cross(u, v)
    return v + q[..., :1] * t + _cross(u, t)


def yaw_quat(q: Array) -> Array:
    """The heading part of q: rotation about world z by q's yaw."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    # (cos yaw, sin yaw) up to a positive factor: R00 and R10 of the rotation matrix (ZYX Euler yaw).
    cy = w * w + x * x - y * y - z * z
    sy = 2.0 * (w * z + x * y)
    norm = (cy * cy + sy * sy) ** 0.5 + 1e-12
    # half-angle quaternion (1 + cos, 0, 0, sin) normalised; a yaw of exactly 180 deg gives (0, 0, 0, 1).
    hw = 1.0 + cy / norm
    hz = sy / norm + (hw < 1e-9) * 1.0
    hnorm = (hw * hw + hz * hz) ** 0.5
    zero = hw * 0.0
    return stack([hw / hnorm, zero, zero, hz / hnorm])


def quat_to_6d(q: Array) -> Array:
    """The first two columns of the rotation matrix, row by row (…, 6): [R00, R01, R10, R11, R20, R21]."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return stack(
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
        ]
    )


def gravity_in_frame(q: Array) -> Array:
    """The unit gravity direction (0, 0, -1) expressed in the frame of q (…, 3)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    # third row of R(q), negated
    return stack([-2.0 * (x * z - w * y), -2.0 * (y * z + w * x), -(1.0 - 2.0 * (x * x + y * y))])
