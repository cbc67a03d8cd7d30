"""Rotation math against MuJoCo's own C functions (the convention every layer shares)."""

import mujoco
import numpy as np
import pytest

from omniclone import rotations as rot


def _unit(rng, n):
    return rot.quat_normalize(rng.normal(size=(n, 4)))


def test_quat_mul_apply_and_matrix_match_mujoco(rng):
    a, b = _unit(rng, 50), _unit(rng, 50)
    v = rng.normal(size=(50, 3))
    prod = rot.quat_mul(a, b)
    rotated = rot.quat_apply(a, v)
    mats = rot.quat_to_matrix(a)
    for i in range(50):
        ref = np.zeros(4)
        mujoco.mju_mulQuat(ref, a[i], b[i])
        np.testing.assert_allclose(prod[i], ref, atol=1e-12)
        ref_v = np.zeros(3)
        mujoco.mju_rotVecQuat(ref_v, v[i], a[i])
        np.testing.assert_allclose(rotated[i], ref_v, atol=1e-12)
        ref_m = np.zeros(9)
        mujoco.mju_quat2Mat(ref_m, a[i])
        np.testing.assert_allclose(mats[i].ravel(), ref_m, atol=1e-12)
    np.testing.assert_allclose(rot.quat_apply_inverse(a, rotated), v, atol=1e-12)


def test_matrix_to_quat_inverts_quat_to_matrix_including_180_degree_turns(rng):
    q = rot.quat_canonical(_unit(rng, 200))
    q[0] = [0.0, 1.0, 0.0, 0.0]  # 180 deg about x: trace -1, the hard branch
    q[1] = [0.0, 0.0, 0.0, 1.0]
    back = rot.matrix_to_quat(rot.quat_to_matrix(q))
    np.testing.assert_allclose(back, q, atol=1e-12)


def test_euler_round_trip_and_yaw(rng):
    roll, pitch, yaw = rng.uniform(-1.2, 1.2, size=(3, 100))
    q = rot.quat_from_euler_xyz(roll, pitch, yaw)
    r2, p2, y2 = rot.quat_to_euler_xyz(q)
    np.testing.assert_allclose(np.stack([r2, p2, y2]), np.stack([roll, pitch, yaw]), atol=1e-10)
    np.testing.assert_allclose(rot.quat_yaw(q), yaw, atol=1e-10)
    heading = rot.quat_yaw_only(q)
    np.testing.assert_allclose(rot.quat_yaw(heading), yaw, atol=1e-10)
    assert np.allclose(heading[:, 1:3], 0.0)


def test_axis_angle_round_trip_and_small_angles(rng):
    aa = rng.normal(size=(100, 3))
    aa /= np.maximum(1.0, np.linalg.norm(aa, axis=1, keepdims=True) / 3.0)  # angles below pi
    np.testing.assert_allclose(rot.quat_to_axis_angle(rot.axis_angle_to_quat(aa)), aa, atol=1e-10)
    tiny = np.array([[1e-10, 0.0, 0.0]])
    np.testing.assert_allclose(rot.quat_to_axis_angle(rot.axis_angle_to_quat(tiny)), tiny, atol=1e-15)


def test_slerp_endpoints_midpoint_and_shortest_path():
    a = rot.yaw_to_quat(np.array(0.0))
    b = rot.yaw_to_quat(np.array(1.0))
    np.testing.assert_allclose(rot.quat_slerp(a, b, 0.0), a, atol=1e-12)
    np.testing.assert_allclose(rot.quat_slerp(a, b, 1.0), b, atol=1e-12)
    assert rot.quat_yaw(rot.quat_slerp(a, b, 0.25)) == pytest.approx(0.25)
    # -b is the same rotation: slerp must take the short way, not spin through 2 pi - 1 rad.
    assert rot.quat_yaw(rot.quat_slerp(a, -b, 0.5)) == pytest.approx(0.5)


def test_angular_velocity_of_constant_rotation():
    dt = 0.02
    t = np.arange(60) * dt
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    w = 2.5
    q = rot.axis_angle_to_quat(axis[None] * (w * t)[:, None])
    q[::3] *= -1  # sign flips in the series must not matter
    omega = rot.angular_velocity_world(q, dt)
    np.testing.assert_allclose(omega, np.broadcast_to(axis * w, omega.shape), atol=1e-9)


def test_gravity_in_frame_is_minus_z_when_upright_and_tilts_with_pitch():
    g = rot.gravity_in_frame(rot.quat_from_euler_xyz(np.array(0.0), np.array(0.3), np.array(1.0)))
    np.testing.assert_allclose(g, [np.sin(0.3), 0.0, -np.cos(0.3)], atol=1e-12)
