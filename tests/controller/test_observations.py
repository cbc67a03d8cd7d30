"""Observation builders: one implementation for numpy and torch, frames and invariances with known answers."""

import numpy as np
import pytest

from omniclone import rotations as rot
from omniclone.controller import arraymath as am
from omniclone.controller import observations as O
from omniclone.embodiment import DEFAULT_JOINT_POS, TRACKED_BODY_INDICES
from omniclone.embodiment.kinematics import g1_kinematics
from omniclone.sim import G1Sim, G1SimConfig
from tests.helpers import swaying_clip

torch = pytest.importorskip("torch")


def _random_inputs(rng, batch=3, frames=5):
    q = rot.quat_normalize(rng.normal(size=(batch, 4)))
    robot = O.RobotInputs(
        joint_pos=rng.normal(size=(batch, 29)), joint_vel=rng.normal(size=(batch, 29)), root_quat=q,
        root_ang_vel_b=rng.normal(size=(batch, 3)), root_pos=rng.normal(size=(batch, 3)), root_lin_vel=rng.normal(size=(batch, 3)),
        body_pos=rng.normal(size=(batch, 14, 3)), body_quat=rot.quat_normalize(rng.normal(size=(batch, 14, 4))),
        body_lin_vel=rng.normal(size=(batch, 14, 3)), body_ang_vel=rng.normal(size=(batch, 14, 3)),
    )
    ref = O.ReferenceWindow(
        joint_pos=rng.normal(size=(batch, frames, 29)), joint_vel=rng.normal(size=(batch, frames, 29)),
        root_pos=rng.normal(size=(batch, frames, 3)), root_quat=rot.quat_normalize(rng.normal(size=(batch, frames, 4))),
        root_lin_vel=rng.normal(size=(batch, frames, 3)), body_pos=rng.normal(size=(batch, frames, 14, 3)),
        body_quat=rot.quat_normalize(rng.normal(size=(batch, frames, 14, 4))), body_lin_vel=rng.normal(size=(batch, 14, 3)),
        body_ang_vel=rng.normal(size=(batch, 14, 3)),
    )
    return robot, ref, rng.normal(size=(batch, 29))


def _to_torch(x):
    return type(x)(**{k: torch.tensor(v, dtype=torch.float32) for k, v in vars(x).items()})


@pytest.mark.parametrize("kind, drift", [("teacher", False), ("student", False), ("student", True)])
def test_numpy_and_torch_builders_agree(rng, kind, drift):
    robot, ref, last = _random_inputs(rng)
    layout = O.layout_for(kind, drift=drift)
    a = O.build_observation(layout, robot, ref, last)
    b = O.build_observation(layout, _to_torch(robot), _to_torch(ref), torch.tensor(last, dtype=torch.float32)).numpy()
    assert a.shape == b.shape == (3, layout.size)
    np.testing.assert_allclose(a, b, atol=2e-5, rtol=1e-5)


def test_layout_sizes_and_token_split():
    t, s = O.teacher_layout(), O.student_layout()
    assert [n for n, _ in t.tokens] == ["proprio", "privileged", "ref_joints", "ref_bodies"]
    assert t.token_sizes == (93, 214, 5 * 58, 5 * 126 + 84) and t.size == 1311
    assert s.token_sizes == (93, 5 * 129) and s.size == 738
    assert O.student_layout((0, 2)).size == 93 + 2 * 129 and s.horizon == 8


def test_arraymath_matches_the_numpy_rotation_module(rng):
    q = rot.quat_normalize(rng.normal(size=(200, 4)))
    v = rng.normal(size=(200, 3))
    np.testing.assert_allclose(am.quat_apply_inverse(q, v), rot.quat_apply_inverse(q, v), atol=1e-12)
    np.testing.assert_allclose(am.gravity_in_frame(q), rot.gravity_in_frame(q), atol=1e-12)
    np.testing.assert_allclose(am.quat_to_6d(q), rot.quat_to_matrix(q)[..., :2].reshape(-1, 6), atol=1e-12)
    # the heading frame: cos/sin of the yaw, and its rotation equal to undoing the yaw quaternion
    c, s = am.heading_cos_sin(q)
    yaw = rot.quat_yaw(q)
    np.testing.assert_allclose(np.stack([c, s], -1), np.stack([np.cos(yaw), np.sin(yaw)], -1), atol=1e-12)
    np.testing.assert_allclose(am.matvec(am.heading_inverse_matrix(c, s), v), rot.quat_apply_inverse(rot.quat_yaw_only(q), v), atol=1e-9)
    pitched_up = np.array([np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0])  # facing straight up: no heading
    assert np.allclose(am.heading_cos_sin(pitched_up), (1.0, 0.0))


def test_proprio_of_the_upright_default_pose_has_gravity_down_and_zero_offsets():
    state = G1Sim(G1SimConfig(with_head=False)).reset()
    robot = O.robot_inputs_from_state(state, privileged=False)
    p = O.proprio_token(robot, np.zeros((1, 29)))[0]
    np.testing.assert_allclose(p[:29], 0.0, atol=1e-12)  # joint pos - default
    np.testing.assert_allclose(p[58:61], [0.0, 0.0, -1.0], atol=1e-12)


def test_student_reference_is_invariant_to_where_and_which_way_the_reference_walks():
    clip = swaying_clip()
    moved = clip.transformed(np.array([3.0, -2.0, 0.0]), yaw=1.1)
    a = O.student_reference_token(O.reference_window([clip.frame(i) for i in range(20, 29)], O.DEFAULT_FUTURE_OFFSETS))
    b = O.student_reference_token(O.reference_window([moved.frame(i) for i in range(20, 29)], O.DEFAULT_FUTURE_OFFSETS))
    np.testing.assert_allclose(a, b, atol=1e-9)
    # the current pelvis sits at (0, 0, height) of its own heading frame
    np.testing.assert_allclose(a[0, :3], [0.0, 0.0, clip.root_pos[20, 2]], atol=1e-9)


def test_teacher_reference_bodies_are_relative_to_the_robot_pelvis():
    clip = swaying_clip()
    frame = clip.frame(10)
    state = G1Sim(G1SimConfig(with_head=False)).reset(frame)
    robot = O.robot_inputs_from_state(state, privileged=True)
    ref = O.reference_window([frame] * 9, O.DEFAULT_FUTURE_OFFSETS)
    token = O.reference_body_token(robot, ref)[0]
    pos0 = token[: 14 * 9].reshape(14, 9)[:, :3]  # first frame, positions
    expect = rot.quat_apply_inverse(state.root_quat, frame.body_pos[TRACKED_BODY_INDICES] - state.root_pos)
    np.testing.assert_allclose(pos0, expect, atol=1e-9)
    # robot on its reference: privileged body positions equal the reference's
    priv = O.privileged_token(robot)[0][: 14 * 15].reshape(14, 15)[:, :3]
    np.testing.assert_allclose(priv, pos0, atol=1e-6)


def test_reference_frames_without_bodies_are_completed_by_fk():
    clip = swaying_clip()
    with_bodies = [clip.frame(i) for i in range(5)]
    without = [clip.frame(i, with_bodies=False) for i in range(5)]
    a = O.reference_window(with_bodies, (0, 1, 2))
    b = O.reference_window(without, (0, 1, 2))
    np.testing.assert_allclose(a.body_pos, b.body_pos, atol=1e-9)
    np.testing.assert_allclose(b.body_lin_vel[0], (clip.body_pos[1] - clip.body_pos[0])[TRACKED_BODY_INDICES] / 0.02, atol=1e-9)


def test_short_reference_windows_repeat_their_last_frame():
    clip = swaying_clip()
    ref = O.reference_window([clip.frame(0), clip.frame(1)], (0, 1, 2, 4, 8))
    np.testing.assert_allclose(ref.joint_pos[0, 2:], np.broadcast_to(clip.joint_pos[1], (3, 29)))
    with pytest.raises(ValueError, match="empty"):
        O.reference_window([], (0,))
    assert g1_kinematics() is not None and DEFAULT_JOINT_POS.shape == (29,)
