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


# quat_to_6d as one product: each entry is 1 or 0 plus a weighted sum of the products q_i q_j (index 4 i + j)
_6D_FROM_QQ = np.zeros((16, 6))
for _col, _terms in enumerate((
    ((2, 2, -2.0), (3, 3, -2.0)),  # R00 = 1 - 2 (y y + z z)
    ((1, 2, 2.0), (0, 3, -2.0)),  # R01 = 2 (x y - w z)
    ((1, 2, 2.0), (0, 3, 2.0)),  # R10 = 2 (x y + w z)
    ((1, 1, -2.0), (3, 3, -2.0)),  # R11 = 1 - 2 (x x + z z)
    ((1, 3, 2.0), (0, 2, -2.0)),  # R20 = 2 (x z - w y)
    ((2, 3, 2.0), (0, 1, 2.0)),  # R21 = 2 (y z + w x)
)):
    for _i, _j, _w in _terms:
        _6D_FROM_QQ[4 * _i + _j, _col] = _w
_6D_CONSTANT = np.array([1.0, 0.0, 0.0, 1.0, 0.0, 0.0])
_HEADING_FROM_QQ = np.zeros((16, 2))
_HEADING_FROM_QQ[[0, 5, 10, 15], 0] = (1.0, 1.0, -1.0, -1.0)  # w w + x x - y y - z z
_HEADING_FROM_QQ[[3, 6], 1] = 2.0  # 2 (w z + x y)
_torch_constants: dict = {}


def _constant(x: Array, value: np.ndarray) -> Array:
    """A numpy constant as x's kind of array (torch: cached per dtype and device, so a GPU copies it once)."""
    if not is_torch(x):
        return value
    key = (id(value), x.dtype, x.device)
    if key not in _torch_constants:
        import torch

        _torch_constants[key] = torch.as_tensor(value, dtype=x.dtype, device=x.device)
    return _torch_constants[key]


def matmul(a: Array, b: Array) -> Array:
    """a @ b over the last two dimensions. numpy calls its matmul; torch sums elementwise products instead, so that
    the result keeps float32 precision on GPUs where mjlab enables TF32 matrix products (10-bit mantissa)."""
    if is_torch(a):
        return (a[..., :, :, None] * b[..., None, :, :]).sum(-2)
    return a @ b


def matvec(m: Array, v: Array) -> Array:
    """m (…, 3, 3) applied to vectors v (…, 3), leading dimensions broadcast."""
    if is_torch(m):
        return (m * v[..., None, :]).sum(-1)
    return (m @ v[..., None])[..., 0]


def _products(q: Array) -> Array:
    """(…, 16): every product q_i q_j of a quaternion's components, at index 4 i + j."""
    return (q[..., :, None] * q[..., None, :]).reshape(tuple(q.shape[:-1]) + (16,))


def heading_cos_sin(q: Array) -> tuple[Array, Array]:
    """cos and sin of q's heading (yaw about world z, as `rotations.quat_yaw`), each (…,); a heading-less q (facing straight
    up or down) gives (1, 0)."""
    r = matmul(_products(q)[..., None, :], _constant(q, _HEADING_FROM_QQ))[..., 0, :]  # (w w + x x - y y - z z, 2 (w z + x y)): R00 and R10, up to |q|^2
    n2 = (r * r).sum(-1)
    keep = (n2 >= 1e-18) * 1.0  # 0 where there is no heading
    scale = keep / (n2**0.5 + 1e-12)
    return r[..., 0] * scale + (1.0 - keep), r[..., 1] * scale


def heading_inverse_matrix(c: Array, s: Array) -> Array:
    """(…, 3, 3): the rotation from the world into the heading frame whose cos, sin are c, s (`heading_cos_sin`)."""
    zero = c * 0.0
    return stack([c, s, zero, -s, c, zero, zero, zero, zero + 1.0]).reshape(tuple(c.shape) + (3, 3))


def quat_to_6d(q: Array) -> Array:
    """The first two columns of the rotation matrix, row by row (…, 6): [R00, R01, R10, R11, R20, R21] (unit q)."""
    return matmul(_products(q)[..., None, :], _constant(q, _6D_FROM_QQ))[..., 0, :] + _constant(q, _6D_CONSTANT)


def gravity_in_frame(q: Array) -> Array:
    """The unit gravity direction (0, 0, -1) expressed in the frame of q (…, 3)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    # third row of R(q), negated
    return stack([-2.0 * (x * z - w * y), -2.0 * (y * z + w * x), -(1.0 - 2.0 * (x * x + y * y))])
