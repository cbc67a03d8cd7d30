"""The FK bridge: body poses equal the G1's kinematics, feet on the floor, velocities, base commands; action spaces and validation."""

from __future__ import annotations

import numpy as np
import pytest

from omniclone import rotations as rot
from omniclone.collect.layout import ACTION_NAMES, GROUPS, default_command
from omniclone.embodiment.bodies import FEET, body_indices
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, JOINT_INDEX, joint_limits
from omniclone.embodiment.kinematics import g1_kinematics
from omniclone.motion.clip import MotionClip
from omniclone.sim.g1sim import G1Sim
from omniclone.vla.action_space import (
    BASE_KEYS,
    PLAN_DIM,
    ActionSpace,
    ActionSpaceError,
    command_plan_vector,
    group_names,
)
from omniclone.vla.fk_bridge import FKBridge
from omniclone.vla.validate import ChunkError, ChunkLimits, validate_chunk

STAND = command_plan_vector(default_command().to_vector())


@pytest.fixture(scope="module")
def bridge() -> FKBridge:
    return FKBridge()


def wave_plan(rng, steps: int = 16, amplitude: float = 0.3) -> np.ndarray:
    plan = np.repeat(STAND[None], steps, 0)
    t = np.arange(steps)[:, None] * 0.02
    plan[:, :29] = DEFAULT_JOINT_POS + amplitude * np.sin(2 * np.pi * 1.5 * t + rng.uniform(0, 6, 29)) * 0.5
    plan[:, :29] = joint_limits().clamp(plan[:, :29])
    yaw = 0.4 * t[:, 0]
    plan[:, 41:45] = rot.quat_from_euler_xyz(0.05 * np.sin(3 * t[:, 0]), 0.1 * t[:, 0], yaw)
    return plan


def test_body_poses_are_the_g1_forward_kinematics(bridge, rng):
    plan = wave_plan(rng)
    frames = bridge.references(plan, 1.0, np.array([0.3, -0.1]))
    root_pos = np.stack([f.root_pos for f in frames])
    root_quat = np.stack([f.root_quat for f in frames])
    pos, quat = g1_kinematics().fk(root_pos, root_quat, plan[:, :29])
    np.testing.assert_allclose(np.stack([f.body_pos for f in frames]), pos, atol=1e-12)
    dots = np.abs(np.sum(np.stack([f.body_quat for f in frames]) * quat, axis=-1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-12)
    for j in (0, 7, 15):  # and Pinocchio itself, on the G1 model the IK uses
        pin_pos, pin_quat = g1_kinematics().pinocchio_fk(root_pos[j], root_quat[j], plan[j, :29])
        np.testing.assert_allclose(frames[j].body_pos, pin_pos, atol=1e-9)
        np.testing.assert_allclose(np.abs(np.sum(frames[j].body_quat * pin_quat, axis=-1)), 1.0, atol=1e-9)
    np.testing.assert_allclose(root_pos[:, :2], np.tile([0.3, -0.1], (16, 1)))  # no base command: stays where anchored
    assert [f.time for f in frames] == pytest.approx(1.0 + 0.02 * np.arange(16))


def test_root_height_puts_the_lower_foot_on_the_floor(bridge):
    crouch = STAND.copy()
    for side in ("left", "right"):
        crouch[JOINT_INDEX[f"{side}_hip_pitch_joint"]] = -0.9
        crouch[JOINT_INDEX[f"{side}_knee_joint"]] = 1.8
        crouch[JOINT_INDEX[f"{side}_ankle_pitch_joint"]] = -0.87
    lift = STAND.copy()
    lift[JOINT_INDEX["left_hip_pitch_joint"]], lift[JOINT_INDEX["left_knee_joint"]] = -0.8, 1.2
    frames = bridge.references(np.stack([STAND, crouch, lift]), 0.0, np.zeros(2))
    ankles = np.stack([f.body_pos[body_indices(FEET), 2] for f in frames])
    np.testing.assert_allclose(ankles.min(axis=1), bridge.sole_height, atol=1e-12)
    assert frames[1].root_pos[2] < frames[0].root_pos[2] - 0.15  # crouching lowers the pelvis
    assert ankles[2, 0] > ankles[2, 1] + 0.05  # a lifted foot stays lifted, the other carries the robot
    # the simulated G1 settled in the default pose (0.2 s; without a balancing tracker it tips over
    # after ~1 s): its ankles are where the bridge puts them
    sim = G1Sim()
    sim.reset()
    for _ in range(10):
        sim.step(DEFAULT_JOINT_POS)
    settled = sim.state().body_pos[body_indices(FEET), 2]
    sim.close()
    np.testing.assert_allclose(settled, bridge.sole_height, atol=0.004)


def test_velocities_are_finite_differences_continuing_the_previous_frame(bridge, rng):
    plan = wave_plan(rng, steps=32)
    whole = bridge.references(plan, 0.0, np.zeros(2))
    tail = bridge.references(plan[16:], 16 * 0.02, np.zeros(2), previous=whole[15])
    clip = MotionClip(50, np.stack([f.root_pos for f in whole]), np.stack([f.root_quat for f in whole]), plan[:, :29])
    for j in range(1, 15):  # interior frames: central differences of the whole plan
        np.testing.assert_allclose(tail[j].joint_vel, clip.joint_vel[16 + j], atol=1e-9)
        np.testing.assert_allclose(tail[j].body_lin_vel, clip.body_lin_vel[16 + j], atol=1e-9)
        np.testing.assert_allclose(tail[j].body_ang_vel, clip.body_ang_vel[16 + j], atol=1e-9)
        np.testing.assert_allclose(tail[j].root_ang_vel, clip.root_ang_vel[16 + j], atol=1e-9)
    # the first frame of the continuation is differenced against the frame before it, not one-sided
    np.testing.assert_allclose(tail[0].joint_vel, clip.joint_vel[16], atol=1e-9)
    np.testing.assert_allclose(tail[0].root_lin_vel, clip.root_lin_vel[16], atol=1e-9)
    with pytest.raises(ValueError):
        tail[0].joint_pos[0] = 1.0  # frames share the plan's arrays: read-only


def test_base_commands_move_and_turn_the_root(bridge):
    space = ActionSpace(group_names(["left_arm", "right_arm", "base_height_command", "navigate_command"]))
    assert space.has_base_height and space.has_base_velocity and not space.has_waist_quat
    steps = 26
    chunk = np.zeros((steps, space.dim))
    chunk[:, :14] = DEFAULT_JOINT_POS[15:29]
    chunk[:, 14] = 0.70  # pelvis height
    chunk[:, 15:18] = [0.5, 0.0, 0.5]  # 0.5 m/s forward while turning at 0.5 rad/s
    plan = bridge.heading_integrated(space.expand(chunk, STAND))
    frames = bridge.references(plan, 0.0, np.array([1.0, 2.0]))
    yaw = rot.quat_yaw(np.stack([f.root_quat for f in frames]))
    np.testing.assert_allclose(np.unwrap(yaw), 0.5 * 0.02 * np.arange(steps), atol=1e-9)
    xy = np.stack([f.root_pos[:2] for f in frames])
    np.testing.assert_allclose(xy[0], [1.0, 2.0])
    assert np.linalg.norm(xy[-1] - xy[0]) == pytest.approx(0.5 * 0.5, rel=0.02)  # 0.5 s at 0.5 m/s, on an arc
    assert xy[-1, 1] > xy[0, 1]  # turning left while walking forward
    np.testing.assert_allclose([f.root_pos[2] for f in frames], 0.70)
    speed = np.linalg.norm(np.stack([f.root_lin_vel[:2] for f in frames[1:-1]]), axis=1)
    np.testing.assert_allclose(speed, 0.5, rtol=0.01)


def test_action_spaces_expand_into_the_plan_and_refuse_unknown_names():
    full = ActionSpace.full()
    assert full.dim == 47 and full.names == ACTION_NAMES and full.has_waist_quat and not full.has_base_height
    arms = ActionSpace(group_names(["left_arm", "right_arm"]))
    fill = STAND.copy()
    fill[0] = 0.123
    chunk = np.full((3, 14), 0.2)
    plan = arms.expand(chunk, fill)
    assert plan.shape == (3, PLAN_DIM)
    np.testing.assert_allclose(plan[:, slice(*GROUPS["left_arm"])], 0.2)
    np.testing.assert_allclose(plan[:, 0], 0.123)  # a column the policy does not predict continues the fill
    assert np.isnan(plan[:, 47:]).all() and len(BASE_KEYS) == 4
    with pytest.raises(ActionSpaceError, match="not part of the omniclone_g1 command"):
        ActionSpace(["left_knee_joint.pos", "gripper"])
    with pytest.raises(ActionSpaceError, match="waist quaternion"):
        ActionSpace(["waist.qw", "waist.qx"])
    with pytest.raises(ActionSpaceError, match="unknown action group"):
        group_names(["legs"])


def test_validation_rejects_what_must_not_move_the_robot():
    space, limits = ActionSpace.full(), ChunkLimits.g1()
    good = np.repeat(default_command().to_vector()[None], 16, 0)
    assert validate_chunk(good, space, 16, limits).shape == (16, 47)
    cases = {
        "shape": good[:, :40],
        "at least 16": good[:10],
        "NaN": np.where(np.arange(47) == 3, np.nan, good),
        "outside": good + np.where(np.arange(47) == 3, 4.0, 0.0),
        "unit quaternion": good * np.where((np.arange(47) >= 41) & (np.arange(47) < 45), 1.5, 1.0),
        "moves": np.concatenate([good[:8], good[8:] + np.where(np.arange(47) == 15, 1.0, 0.0)]),
        "not numeric": [["a"] * 47] * 16,
    }
    for expected, chunk in cases.items():
        with pytest.raises(ChunkError, match=expected):
            validate_chunk(chunk, space, 16, limits)
    # a small overshoot is clipped into range, not rejected
    over = good.copy()
    over[:, 3] = joint_limits().upper[3] + 0.05
    over[:, 29] = 1.03
    over[:, 30] = -0.1  # a briefly trained ACT's open hand
    clipped = validate_chunk(over, space, 16, limits)
    assert clipped[0, 3] == joint_limits().upper[3] and clipped[0, 29] == 1.0 and clipped[0, 30] == 0.0
    with pytest.raises(ChunkError, match="outside"):  # hand registers (0-1000) instead of closures
        validate_chunk(good + np.where(np.arange(47) == 30, 500.0, 0.0), space, 16, limits)
    # a regressed waist quaternion (norm 0.84, as a briefly trained ACT gives) is normalised
    shrunk = good * np.where((np.arange(47) >= 41) & (np.arange(47) < 45), 0.84, 1.0)
    normalised = validate_chunk(shrunk, space, 16, limits)
    np.testing.assert_allclose(np.linalg.norm(normalised[:, 41:45], axis=1), 1.0)
    np.testing.assert_allclose(normalised[:, 41:45], good[:, 41:45])
