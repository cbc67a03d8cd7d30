"""Batched numpy FK and Pinocchio FK against MuJoCo's xpos / xquat for random configurations."""

import mujoco
import numpy as np
import pytest

from omniclone import rotations as rot
from omniclone.embodiment import BODY_NAMES, TRACKED_BODIES
from omniclone.embodiment.kinematics import g1_kinematics
from omniclone.embodiment.scene import SceneOptions, build_g1_model
from tests.helpers import random_configurations


@pytest.fixture(scope="module")
def mujoco_fk():
    model = build_g1_model(SceneOptions(with_head=False))
    data = mujoco.MjData(model)
    ids = [model.body(n).id for n in BODY_NAMES]

    def fk(root_pos, root_quat, joint_pos):
        data.qpos[:3], data.qpos[3:7], data.qpos[7:36] = root_pos, root_quat, joint_pos
        mujoco.mj_kinematics(model, data)
        return data.xpos[ids].copy(), data.xquat[ids].copy()

    return fk


def test_batched_fk_equals_mujoco(mujoco_fk, rng):
    root_pos, root_quat, joint_pos = random_configurations(rng, 64)
    pos, quat = g1_kinematics().fk(root_pos, root_quat, joint_pos)
    assert pos.shape == (64, 30, 3) and quat.shape == (64, 30, 4)
    for i in range(64):
        ref_pos, ref_quat = mujoco_fk(root_pos[i], root_quat[i], joint_pos[i])
        assert np.abs(pos[i] - ref_pos).max() < 1e-6
        assert rot.quat_error_angle(quat[i], ref_quat).max() < 1e-6


def test_pinocchio_fk_equals_mujoco(mujoco_fk, rng):
    kin = g1_kinematics()
    root_pos, root_quat, joint_pos = random_configurations(rng, 32)
    for i in range(32):
        pos, quat = kin.pinocchio_fk(root_pos[i], root_quat[i], joint_pos[i])
        ref_pos, ref_quat = mujoco_fk(root_pos[i], root_quat[i], joint_pos[i])
        assert np.abs(pos - ref_pos).max() < 1e-6
        assert rot.quat_error_angle(quat, ref_quat).max() < 1e-6


def test_pinocchio_configuration_round_trip(rng):
    kin = g1_kinematics()
    root_pos, root_quat, joint_pos = random_configurations(rng, 1)
    q = kin.to_pinocchio_q(root_pos[0], root_quat[0], joint_pos[0])
    p, qu, j = kin.from_pinocchio_q(q)
    np.testing.assert_allclose(p, root_pos[0])
    assert rot.quat_error_angle(qu, root_quat[0]) < 1e-12
    np.testing.assert_allclose(j, joint_pos[0])


def test_subsets_batch_shapes_and_matrices(rng):
    kin = g1_kinematics()
    root_pos, root_quat, joint_pos = random_configurations(rng, 12)
    all_pos, all_quat = kin.fk(root_pos, root_quat, joint_pos)
    sub_pos, sub_quat = kin.fk(root_pos.reshape(3, 4, 3), root_quat.reshape(3, 4, 4), joint_pos.reshape(3, 4, 29), TRACKED_BODIES)
    assert sub_pos.shape == (3, 4, 14, 3)
    idx = [BODY_NAMES.index(b) for b in TRACKED_BODIES]
    np.testing.assert_allclose(sub_pos.reshape(12, 14, 3), all_pos[:, idx])
    _, mats = kin.fk(root_pos, root_quat, joint_pos, ["left_wrist_yaw_link"], as_matrix=True)
    np.testing.assert_allclose(mats[:, 0], rot.quat_to_matrix(all_quat[:, BODY_NAMES.index("left_wrist_yaw_link")]), atol=1e-12)
    # one root pose broadcast over many joint configurations
    pos_b, _ = kin.fk(root_pos[0], root_quat[0], joint_pos)
    assert pos_b.shape == (12, 30, 3)
    with pytest.raises(ValueError, match="last dimension 29"):
        kin.fk(root_pos, root_quat, joint_pos[:, :28])
