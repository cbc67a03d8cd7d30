"""The G1's facts equal mjlab's own G1 configuration, read from mjlab at test time."""

import re

import mujoco
import numpy as np
import pytest

from omniclone.embodiment import (
    ACTION_SCALE,
    ARMATURE,
    BODY_NAMES,
    DEFAULT_JOINT_POS,
    DEFAULT_ROOT_HEIGHT,
    EFFORT_LIMIT,
    JOINT_NAMES,
    KD,
    KP,
    TRACKED_BODIES,
    joint_limits,
)
from omniclone.embodiment.assets import g1_mjcf_path
from omniclone.embodiment.joint_maps import ISAACLAB_JOINT_NAMES, ISAACLAB_TO_SDK, SDK_TO_ISAACLAB, reorder_map


@pytest.fixture(scope="module")
def raw_model():
    return mujoco.MjModel.from_xml_path(str(g1_mjcf_path()))


def test_joint_and_body_order_is_the_mjcf_order(raw_model):
    joints = [raw_model.joint(i).name for i in range(raw_model.njnt) if raw_model.jnt_type[i] != mujoco.mjtJoint.mjJNT_FREE]
    assert tuple(joints) == JOINT_NAMES
    assert tuple(raw_model.body(i).name for i in range(1, raw_model.nbody)) == BODY_NAMES


def test_joint_limits_are_the_mjcf_ranges(raw_model):
    lim = joint_limits()
    for i, name in enumerate(JOINT_NAMES):
        np.testing.assert_allclose([lim.lower[i], lim.upper[i]], raw_model.joint(name).range)
    soft = lim.soft(0.9)
    np.testing.assert_allclose(soft.upper - soft.lower, 0.9 * (lim.upper - lim.lower))


def _mjlab_per_joint():
    """(stiffness, damping, effort, armature) per joint from mjlab's G1 actuator configs."""
    from mjlab.asset_zoo.robots.unitree_g1.g1_constants import G1_ARTICULATION

    table = {}
    for cfg in G1_ARTICULATION.actuators:
        for joint in JOINT_NAMES:
            if any(re.fullmatch(expr, joint) for expr in cfg.target_names_expr):
                assert joint not in table, f"{joint} matched twice"
                table[joint] = (cfg.stiffness, cfg.damping, cfg.effort_limit, cfg.armature)
    return table


def test_gains_armature_and_effort_equal_mjlab():
    table = _mjlab_per_joint()
    assert set(table) == set(JOINT_NAMES)
    for i, joint in enumerate(JOINT_NAMES):
        kp, kd, effort, armature = table[joint]
        assert KP[i] == pytest.approx(kp, rel=1e-8), joint
        assert KD[i] == pytest.approx(kd, rel=1e-8), joint
        assert EFFORT_LIMIT[i] == pytest.approx(effort), joint
        assert ARMATURE[i] == pytest.approx(armature, rel=1e-12), joint
    # kp = armature * (2 pi 10 Hz)^2 and damping ratio 2, by construction
    omega = 2 * np.pi * 10.0
    np.testing.assert_allclose(KP, ARMATURE * omega**2)
    np.testing.assert_allclose(KD, 2 * 2.0 * ARMATURE * omega)


def test_action_scale_equals_mjlab():
    from mjlab.asset_zoo.robots import G1_ACTION_SCALE

    for i, joint in enumerate(JOINT_NAMES):
        matches = [v for expr, v in G1_ACTION_SCALE.items() if re.fullmatch(expr, joint)]
        assert len(matches) == 1, joint
        assert ACTION_SCALE[i] == pytest.approx(matches[0], rel=1e-8), joint


def test_default_pose_equals_mjlab_tracking_default():
    from mjlab.asset_zoo.robots import get_g1_robot_cfg

    init = get_g1_robot_cfg().init_state
    assert DEFAULT_ROOT_HEIGHT == pytest.approx(init.pos[2])
    for i, joint in enumerate(JOINT_NAMES):
        matches = [v for expr, v in init.joint_pos.items() if re.fullmatch(expr, joint)]
        expected = matches[0] if matches else 0.0
        assert DEFAULT_JOINT_POS[i] == pytest.approx(expected), joint


def test_tracked_bodies_equal_mjlab_tracking_task():
    from mjlab.tasks.tracking.config.g1.env_cfgs import unitree_g1_flat_tracking_env_cfg

    cmd = unitree_g1_flat_tracking_env_cfg().commands["motion"]
    assert tuple(cmd.body_names) == TRACKED_BODIES
    assert cmd.anchor_body_name == "torso_link"


def test_isaaclab_index_map_is_a_permutation_and_round_trips(rng):
    assert sorted(SDK_TO_ISAACLAB.tolist()) == list(range(29))
    q = rng.normal(size=(5, 29))
    np.testing.assert_array_equal(q[:, SDK_TO_ISAACLAB][:, ISAACLAB_TO_SDK], q)
    assert [JOINT_NAMES[i] for i in SDK_TO_ISAACLAB] == list(ISAACLAB_JOINT_NAMES)
    np.testing.assert_array_equal(reorder_map(JOINT_NAMES, ISAACLAB_JOINT_NAMES), SDK_TO_ISAACLAB)
    # IsaacLab traverses the tree breadth first: the three tree roots' first joints come first.
    assert ISAACLAB_JOINT_NAMES[:3] == ("left_hip_pitch_joint", "right_hip_pitch_joint", "waist_yaw_joint")
    with pytest.raises(KeyError):
        reorder_map(JOINT_NAMES, ("no_such_joint",))
