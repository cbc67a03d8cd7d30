"""G1Sim: resets, stepping at 50 Hz with PD at physics rate, the state it reports, rendering and video."""

import mujoco
import numpy as np
import pytest

from omniclone import rotations as rot
from omniclone.embodiment import BODY_NAMES, DEFAULT_JOINT_POS, EFFORT_LIMIT, JOINT_NAMES, KD, KP
from omniclone.embodiment import head as H
from omniclone.sim import G1Sim, G1SimConfig
from omniclone.sim.playback import render_clip
from omniclone.sim.video import VideoWriter, read_video_frames
from tests.helpers import swaying_clip


@pytest.fixture(scope="module")
def sim():
    s = G1Sim()
    yield s
    s.close()


def test_reset_to_a_reference_frame_reproduces_it(sim):
    clip = swaying_clip()
    frame = clip.frame(25)
    state = sim.reset(frame)
    np.testing.assert_allclose(state.joint_pos, frame.joint_pos)
    np.testing.assert_allclose(state.root_pos, frame.root_pos)
    np.testing.assert_allclose(state.root_lin_vel, frame.root_lin_vel)
    np.testing.assert_allclose(state.root_ang_vel, frame.root_ang_vel, atol=1e-12)
    np.testing.assert_allclose(state.body_pos, frame.body_pos, atol=1e-9)
    np.testing.assert_allclose(sim.pd_targets, frame.joint_pos)


def test_step_advances_one_control_period_with_four_physics_steps(sim):
    sim.reset()
    assert sim.physics_dt == 0.005 and sim.control_dt == pytest.approx(0.02)
    sim.step(DEFAULT_JOINT_POS)
    assert sim.time == pytest.approx(0.02)
    sim.step(DEFAULT_JOINT_POS)
    assert sim.time == pytest.approx(0.04)


def test_pd_torque_is_kp_kd_law_clipped_to_effort(sim):
    sim.reset()
    state = sim.state()
    target = DEFAULT_JOINT_POS + 0.01
    sim.data.ctrl[:29] = target
    mujoco.mj_forward(sim.model, sim.data)
    expected = np.clip(KP * (target - state.joint_pos) - KD * state.joint_vel, -EFFORT_LIMIT, EFFORT_LIMIT)
    np.testing.assert_allclose(sim.data.actuator_force[:29], expected, rtol=1e-9, atol=1e-9)
    sim.data.ctrl[:29] = state.joint_pos + 3.0  # far beyond any joint: every motor saturates
    mujoco.mj_forward(sim.model, sim.data)
    np.testing.assert_allclose(sim.data.actuator_force[:29], EFFORT_LIMIT, rtol=1e-9)


def test_body_velocities_equal_mujoco_object_velocity(sim):
    sim.reset(swaying_clip().frame(30))
    for _ in range(3):
        sim.step(DEFAULT_JOINT_POS)
    state = sim.state()
    vel = np.zeros(6)
    for b, name in enumerate(BODY_NAMES):
        mujoco.mj_objectVelocity(sim.model, sim.data, mujoco.mjtObj.mjOBJ_XBODY, sim.model.body(name).id, vel, 0)
        np.testing.assert_allclose(state.body_ang_vel[b], vel[:3], atol=1e-9)
        np.testing.assert_allclose(state.body_lin_vel[b], vel[3:], atol=1e-9)


def test_imu_reports_pelvis_orientation_and_body_frame_rate(sim):
    sim.reset(swaying_clip().frame(10))
    sim.step(DEFAULT_JOINT_POS)
    s = sim.state()
    assert rot.quat_error_angle(s.imu_quat, s.root_quat) < 1e-9  # the IMU site is not rotated in the pelvis
    np.testing.assert_allclose(s.imu_gyro, rot.quat_apply_inverse(s.root_quat, s.root_ang_vel), atol=1e-9)
    assert s.head_pos.shape == (2,)


def test_holding_the_default_pose_keeps_the_robot_up_for_a_short_while(sim):
    sim.reset()
    for _ in range(10):
        sim.step(DEFAULT_JOINT_POS)
    s = sim.state()
    assert 0.65 < s.root_pos[2] < 0.8
    assert np.abs(s.joint_pos - DEFAULT_JOINT_POS).max() < 0.25


def test_head_targets_are_clipped_to_the_head_range(sim):
    sim.reset()
    for _ in range(25):
        sim.step(DEFAULT_JOINT_POS, head_targets=np.array([3.0, -3.0]))
    head = sim.state().head_pos
    assert head[0] == pytest.approx(H.HEAD_UPPER[0], abs=0.03)
    assert head[1] == pytest.approx(H.HEAD_LOWER[1], abs=0.03)


def test_render_head_and_tracking_cameras(sim):
    sim.reset()
    head = sim.render()
    assert head.shape == (480, 640, 3) and head.dtype == np.uint8
    assert head.std() > 5  # a real scene, not a blank frame
    track = sim.render(H.TRACKING_CAMERA_NAME, 240, 320)
    assert track.shape == (240, 320, 3) and track.std() > 5


def test_kinematic_playback_writes_a_decodable_mp4(tmp_path):
    clip = swaying_clip(seconds=1.0)
    summary = render_clip(clip, tmp_path / "clip.mp4", fps=10, width=160, height=120)
    frames = read_video_frames(summary.path)
    assert summary.frames == len(frames) == 11
    assert frames[0].shape == (120, 160, 3)


def test_video_writer_validates_frames(tmp_path):
    with VideoWriter(tmp_path / "v.mp4", 30) as video:
        with pytest.raises(ValueError, match="even frame sizes"):
            video.write(np.zeros((11, 16, 3), np.uint8))
        with pytest.raises(ValueError, match="uint8"):
            video.write(np.zeros((10, 16, 3), np.float32))


def test_actuator_order_matches_joint_names():
    s = G1Sim(G1SimConfig(with_head=False))
    assert s.model.nu == 29
    assert [s.model.joint(s.model.actuator_trnid[i, 0]).name for i in range(29)] == list(JOINT_NAMES)
    assert s.state().head_pos is None
