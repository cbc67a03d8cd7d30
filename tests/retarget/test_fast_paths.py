"""The per-frame fast paths give what the general forms give: MuJoCo link poses against Pinocchio's frames, the
IK's MuJoCo placements against Pinocchio's, the one-frame floor shift and angular velocities against the batched
forms, the box QP with equality-held variables against a general solver."""

import dataclasses

import numpy as np
from scipy.optimize import minimize

from omniclone import rotations as rot
from omniclone.embodiment import BODY_NAMES, DEFAULT_JOINT_POS, TRACKED_BODIES, joint_limits
from omniclone.embodiment.kinematics import g1_kinematics
from omniclone.retarget.ik import FrameTask, G1IK, IKState, solve_box_qp
from omniclone.retarget.retargeter import _angular_velocity, floor_shift


def _random_state(rng) -> IKState:
    lim = joint_limits()
    quat = rng.normal(size=4)
    return IKState(rng.normal(scale=0.5, size=3) + np.array([0.0, 0.0, 0.8]), quat / np.linalg.norm(quat),
                   rng.uniform(lim.lower, lim.upper))


def test_link_poses_match_pinocchio_frames(rng):
    ik = G1IK()
    for _ in range(5):
        state = _random_state(rng)
        pos, quat, mat = ik.link_poses(state)
        ref_pos, ref_quat = ik.frame_poses(state, list(BODY_NAMES))
        np.testing.assert_allclose(pos, ref_pos, atol=1e-12)
        np.testing.assert_allclose(quat, ref_quat, atol=1e-12)
        assert np.all(quat[:, 0] >= 0.0)
        np.testing.assert_allclose(mat, rot.quat_to_matrix(ref_quat), atol=1e-12)


def test_ik_link_path_and_pinocchio_frame_path_give_the_same_solution(rng):
    """Every task frame a link: the IK reads link poses from MuJoCo and builds the frame Jacobians from Pinocchio's
    world-frame joint Jacobian in one product; with that switched off (as for a site task) it reads Pinocchio's
    frames and frame Jacobians one by one. Both solve the same problem, tasks restricted to some joints included."""
    from omniclone.embodiment.g1 import JOINT_NAMES

    lim = joint_limits()
    q = np.clip(DEFAULT_JOINT_POS + rng.normal(scale=0.4, size=29), lim.lower + 0.05, lim.upper - 0.05)
    pos, quat = g1_kinematics().fk(np.array([0.05, 0.0, 0.76]), np.array([1.0, 0.0, 0.0, 0.0]), q)
    tasks = [FrameTask(b, pos[BODY_NAMES.index(b)], quat[BODY_NAMES.index(b)], 1.0, 0.3) for b in TRACKED_BODIES]
    arm = tuple(i for i, n in enumerate(JOINT_NAMES) if n.startswith("right_") and ("shoulder" in n or "elbow" in n))
    tasks.append(FrameTask("right_elbow_link", pos[BODY_NAMES.index("right_elbow_link")] + 0.05, None, 2.0, 0.0, joints=arm))
    ik = G1IK()
    via_mujoco = ik.solve(tasks, IKState(), dt=0.02, iterations=6)
    assert len(ik._layouts) == 1
    key, layout = next(iter(ik._layouts.items()))
    assert layout.link_rows is not None
    ik._layouts[key] = dataclasses.replace(layout, link_rows=None)
    via_pinocchio = ik.solve(tasks, IKState(), dt=0.02, iterations=6)
    np.testing.assert_allclose(via_mujoco.joint_pos, via_pinocchio.joint_pos, atol=1e-9)
    np.testing.assert_allclose(via_mujoco.root_pos, via_pinocchio.root_pos, atol=1e-9)
    assert np.abs(via_mujoco.joint_pos - DEFAULT_JOINT_POS).max() > 0.1  # it did move towards the targets
    # a site among the frames: Pinocchio's placements, and the solve still works
    site = G1IK()
    site.solve(tasks + [FrameTask("left_palm", pos[BODY_NAMES.index("left_wrist_yaw_link")], None, 0.1, 0.0)], IKState())
    assert next(iter(site._layouts.values())).link_rows is None


def test_one_frame_floor_shift_equals_the_batched_form(rng):
    soles = rng.uniform(-0.05, 0.05, size=(200, 2))
    contact = rng.choice([0.0, 0.3, 0.6, 1.0], size=(200, 2))
    batched = floor_shift(soles, contact)
    single = np.array([float(floor_shift(s, c)) for s, c in zip(soles, contact)])
    np.testing.assert_array_equal(single, batched)
    # both feet planted at different heights: the lower one goes to the floor, the higher one stays above it
    assert float(floor_shift(np.array([0.02, -0.01]), np.array([1.0, 1.0]))) == 0.01
    # nothing planted: only a sole below the floor moves the body (up)
    assert float(floor_shift(np.array([0.03, 0.02]), np.array([0.0, 0.2]))) == 0.0
    assert float(floor_shift(np.array([-0.004, 0.02]), np.array([0.0, 0.2]))) == 0.004


def test_angular_velocity_equals_the_rotation_vector_of_the_relative_turn(rng):
    dt = 0.02
    before = rng.normal(size=(30, 4))
    before /= np.linalg.norm(before, axis=1, keepdims=True)
    # small turns, large ones (beyond pi, so the relative quaternion's w < 0), and none at all
    turns = rot.axis_angle_to_quat(rng.normal(size=(30, 3)) * np.repeat([0.05, 2.5, 0.0], 10)[:, None])
    quat = rot.quat_mul(turns, before) * np.where(rng.random(30) < 0.5, -1.0, 1.0)[:, None]
    expected = rot.quat_to_axis_angle(rot.quat_mul(quat, rot.quat_conj(before))) / dt
    got = _angular_velocity(quat, before, dt)
    np.testing.assert_allclose(got, expected, atol=1e-9)
    assert np.abs(got[10:20]).max() > 50.0 and np.abs(got[20:]).max() < 1e-9


def test_box_qp_with_variables_held_by_equal_bounds(rng):
    """lo == hi (a joint at its limit with no speed budget left) holds a variable; the others are solved around it."""
    for _ in range(20):
        n = 10
        M = rng.normal(size=(n, n))
        H = M @ M.T + 0.1 * np.eye(n)
        g = rng.normal(size=n) * 3
        lo, hi = -rng.uniform(0.0, 0.5, n), rng.uniform(0.0, 0.5, n)
        held = rng.random(n) < 0.3
        lo[held] = hi[held] = 0.0
        x = solve_box_qp(H, g, lo, hi)
        f = lambda z: 0.5 * z @ H @ z + g @ z  # noqa: E731
        ref = minimize(f, np.zeros(n), jac=lambda z: H @ z + g, bounds=list(zip(lo, hi)), method="L-BFGS-B", options={"ftol": 1e-15, "gtol": 1e-12})
        assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12)
        np.testing.assert_array_equal(x[held], 0.0)
        assert f(x) <= f(ref.x) + 1e-8
