"""Vectorised rotation math on numpy arrays, quaternions in **w x y z** order.

One implementation for every layer (motion, FK, sim, observations): arrays of any
leading batch shape in, arrays out, no hidden state. Conversions to x y z w happen
only at file and wire boundaries (`xyzw_to_wxyz`, `wxyz_to_xyzw`).
"""

from __future__ import annotations

import numpy as np

Array = np.ndarray


def xyzw_to_wxyz(q: Array) -> Array:
    """Reorder quaternions stored x y z w (LAFAN1 CSV, GMR, Pinocchio) to w x y z."""
    q = np.asarray(q)
    return np.concatenate([q[..., 3:4], q[..., :3]], axis=-1)


def wxyz_to_xyzw(q: Array) -> Array:
    """Reorder w x y z quaternions to x y z w."""
    q = np.asarray(q)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def quat_normalize(q: Array) -> Array:
    """Unit quaternions; a zero quaternion stays zero rather than NaN."""
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    return q / np.where(n > 0.0, n, 1.0)


def quat_canonical(q: Array) -> Array:
    """Quaternions with w >= 0 (q and -q are the same rotation)."""
    return np.where(q[..., :1] < 0.0, -q, q)


def quat_conj(q: Array) -> Array:
    """Conjugate (the inverse of a unit quaternion)."""
    return q * np.array([1.0, -1.0, -1.0, -1.0], dtype=q.dtype)


def quat_mul(a: Array, b: Array) -> Array:
    """Hamilton product a * b (apply b first, then a)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_apply(q: Array, v: Array) -> Array:
    """Rotate vectors v (…, 3) by unit quaternions q (…, 4)."""
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_apply_inverse(q: Array, v: Array) -> Array:
    """Rotate vectors v by the inverse of unit quaternions q (world → body frame)."""
    return quat_apply(quat_conj(q), v)


def quat_to_matrix(q: Array) -> Array:
    """Rotation matrices (…, 3, 3) from unit quaternions (…, 4)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    rows = [
        np.stack([1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)], axis=-1),
        np.stack([2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)], axis=-1),
        np.stack([2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)], axis=-1),
    ]
    return np.stack(rows, axis=-2)


def matrix_to_quat(r: Array) -> Array:
    """Unit quaternions (w >= 0) from rotation matrices, numerically stable branch per element."""
    r = np.asarray(r, dtype=np.float64)
    m00, m11, m22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    trace = m00 + m11 + m22
    # Four candidate (unnormalised) quaternions; each is accurate where its pivot is large.
    cand = np.stack(
        [
            np.stack([1 + trace, r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]], -1),
            np.stack([r[..., 2, 1] - r[..., 1, 2], 1 + m00 - m11 - m22, r[..., 0, 1] + r[..., 1, 0], r[..., 0, 2] + r[..., 2, 0]], -1),
            np.stack([r[..., 0, 2] - r[..., 2, 0], r[..., 0, 1] + r[..., 1, 0], 1 - m00 + m11 - m22, r[..., 1, 2] + r[..., 2, 1]], -1),
            np.stack([r[..., 1, 0] - r[..., 0, 1], r[..., 0, 2] + r[..., 2, 0], r[..., 1, 2] + r[..., 2, 1], 1 - m00 - m11 + m22], -1),
        ],
        axis=-2,
    )
    pivot = np.argmax(np.stack([trace, m00, m11, m22], -1), axis=-1)
    q = np.take_along_axis(cand, pivot[..., None, None], axis=-2)[..., 0, :]
    return quat_canonical(quat_normalize(q))


def axis_angle_to_quat(axis_angle: Array) -> Array:
    """Quaternions from rotation vectors (axis * angle)."""
    angle = np.linalg.norm(axis_angle, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(x/2)/x → 1/2 as x → 0
    scale = np.where(angle > 1e-8, np.sin(half) / np.where(angle > 1e-8, angle, 1.0), 0.5 - angle**2 / 48.0)
    return np.concatenate([np.cos(half), axis_angle * scale], axis=-1)


def quat_to_axis_angle(q: Array) -> Array:
    """Rotation vectors (axis * angle, angle in [0, pi]) from unit quaternions."""
    q = quat_canonical(q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    scale = np.where(s > 1e-8, angle / np.where(s > 1e-8, s, 1.0), 2.0)
    return q[..., 1:] * scale


def quat_angle(q: Array) -> Array:
    """Rotation angle in [0, pi] of each unit quaternion."""
    return 2.0 * np.arctan2(np.linalg.norm(q[..., 1:], axis=-1), np.abs(q[..., 0]))


def quat_error_angle(a: Array, b: Array) -> Array:
    """Angle (rad) of the rotation taking b to a."""
    return quat_angle(quat_mul(a, quat_conj(b)))


def quat_from_euler_xyz(roll: Array, pitch: Array, yaw: Array) -> Array:
    """Quaternions from intrinsic roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    cr, sr = np.cos(0.5 * roll), np.sin(0.5 * roll)
    cp, sp = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    cy, sy = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


def quat_to_euler_xyz(q: Array) -> tuple[Array, Array, Array]:
    """(roll, pitch, yaw) of unit quaternions, the inverse of `quat_from_euler_xyz`."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def quat_yaw(q: Array) -> Array:
    """Heading angle (rad) about world z of each unit quaternion."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def yaw_to_quat(yaw: Array) -> Array:
    """Quaternions of pure rotations about world z."""
    yaw = np.asarray(yaw, dtype=np.float64)
    zeros = np.zeros_like(yaw)
    return np.stack([np.cos(0.5 * yaw), zeros, zeros, np.sin(0.5 * yaw)], axis=-1)


def quat_yaw_only(q: Array) -> Array:
    """The heading part of each rotation (roll and pitch removed)."""
    return yaw_to_quat(quat_yaw(q))


def quat_slerp(a: Array, b: Array, t: Array) -> Array:
    """Spherical interpolation from a (t=0) to b (t=1), shortest path, any batch shape."""
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0.0, -b, b)
    # Angle between the two unit 4-vectors, well conditioned for nearby quaternions.
    theta = 2.0 * np.arctan2(np.linalg.norm(a - b, axis=-1, keepdims=True), np.linalg.norm(a + b, axis=-1, keepdims=True))
    close = theta < 1e-9
    sin_theta = np.where(close, 1.0, np.sin(theta))
    wa = np.where(close, 1.0 - t, np.sin((1.0 - t) * theta) / sin_theta)
    wb = np.where(close, t, np.sin(t * theta) / sin_theta)
    return quat_normalize(wa * a + wb * b)


def quat_continuous(q: Array, axis: int = 0) -> Array:
    """Flip signs along a time axis so consecutive quaternions lie in one hemisphere."""
    q = np.moveaxis(np.array(q, dtype=np.float64), axis, 0)
    if len(q) > 1:
        dots = np.sum(q[1:] * q[:-1], axis=-1)
        flips = np.cumprod(np.where(dots < 0.0, -1.0, 1.0), axis=0)
        q[1:] *= flips[..., None]
    return np.moveaxis(q, 0, axis)


def angular_velocity_world(q: Array, dt: float) -> Array:
    """World-frame angular velocity from a time series of quaternions (T, …, 4), central differences."""
    q = quat_continuous(q, axis=0)
    T = q.shape[0]
    if T < 2:
        return np.zeros(q.shape[:-1] + (3,))
    omega = np.empty(q.shape[:-1] + (3,))
    # Finite rotation between neighbours, expressed in the world frame: q[i+1] * conj(q[i]).
    step = quat_to_axis_angle(quat_mul(q[1:], quat_conj(q[:-1]))) / dt
    omega[0] = step[0]
    omega[-1] = step[-1]
    if T > 2:
        omega[1:-1] = 0.5 * (step[1:] + step[:-1])
    return omega


def gravity_in_frame(q: Array) -> Array:
    """The unit gravity direction (0, 0, -1) expressed in the frame of each orientation."""
    g = np.broadcast_to(np.array([0.0, 0.0, -1.0]), q.shape[:-1] + (3,))
    return quat_apply_inverse(q, g)
