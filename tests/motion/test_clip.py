"""MotionClip: derived quantities against closed forms, resampling, slicing, mirroring, concatenation."""

import numpy as np
import pytest

from omniclone import rotations as rot
from omniclone.embodiment import BODY_NAMES, TRACKED_BODIES
from omniclone.embodiment.kinematics import g1_kinematics
from omniclone.motion import MotionClip, concatenate
from tests.helpers import swaying_clip


def test_velocities_match_closed_forms():
    clip = swaying_clip(seconds=2.0, fps=100.0, speed=0.5, yaw_rate=0.3)
    t = clip.times
    inner = slice(2, -2)
    np.testing.assert_allclose(clip.root_lin_vel[inner, 0], 0.5, atol=1e-9)
    np.testing.assert_allclose(clip.root_lin_vel[inner, 1], 0.02 * 2 * np.pi * np.cos(2 * np.pi * t[inner]), atol=2e-3)
    np.testing.assert_allclose(clip.root_ang_vel[:, 2], 0.3, atol=1e-9)
    expected = 0.2 * 2 * np.pi * np.cos(2 * np.pi * t)[:, None] * np.linspace(0.2, 1.0, 29)[None]
    np.testing.assert_allclose(clip.joint_vel[inner], expected[inner], atol=5e-3)


def test_body_states_come_from_fk_and_body_velocities_from_them():
    clip = swaying_clip()
    pos, quat = g1_kinematics().fk(clip.root_pos[7], clip.root_quat[7], clip.joint_pos[7])
    np.testing.assert_allclose(clip.body_pos[7], pos)
    np.testing.assert_allclose(clip.body_quat[7], quat)
    assert clip.body_pos.shape == (clip.num_frames, 30, 3)
    np.testing.assert_allclose(clip.body_pos[:, 0], clip.root_pos, atol=1e-12)
    i = 20
    np.testing.assert_allclose(clip.body_lin_vel[i], (clip.body_pos[i + 1] - clip.body_pos[i - 1]) / (2 * clip.dt), atol=1e-9)
    assert clip.body_positions(TRACKED_BODIES).shape == (clip.num_frames, 14, 3)
    with pytest.raises(ValueError):
        clip.body_pos[0, 0, 0] = 1.0  # cached arrays are read-only


def test_resample_keeps_time_span_and_interpolates():
    clip = swaying_clip(seconds=3.0, fps=30.0)
    up = clip.resample(50.0)
    assert up.fps == 50.0 and up.num_frames == 151 and up.duration == pytest.approx(clip.duration)
    # the root x moves linearly: linear interpolation reproduces it exactly
    np.testing.assert_allclose(up.root_pos[:, 0], 0.5 * up.times, atol=1e-12)
    np.testing.assert_allclose(rot.quat_yaw(up.root_quat), 0.3 * up.times, atol=1e-9)
    np.testing.assert_allclose(up.resample(30.0).joint_pos, clip.joint_pos, atol=1e-2)
    assert clip.resample(30.0) is clip
    with pytest.raises(ValueError):
        clip.resample(0.0)


def test_played_at_retimes_the_clip_at_its_own_frame_rate():
    clip = swaying_clip(seconds=3.0, fps=50.0, speed=0.5, yaw_rate=0.3)
    fast = clip.played_at(1.5)
    assert fast.fps == 50.0 and fast.num_frames == 101 and fast.duration == pytest.approx(clip.duration / 1.5)
    np.testing.assert_allclose(fast.root_pos[:, 0], 0.5 * 1.5 * fast.times, atol=1e-12)  # the root moves 1.5 x as fast
    np.testing.assert_allclose(fast.root_lin_vel[2:-2, 0], 0.75, atol=1e-9)
    np.testing.assert_allclose(fast.joint_pos[::2], clip.joint_pos[::3], atol=1e-12)  # frame 2k is the clip's frame 3k
    slow = clip.played_at(0.5)
    assert slow.num_frames == 2 * clip.num_frames - 1
    np.testing.assert_allclose(slow.joint_pos[::2], clip.joint_pos, atol=1e-12)
    assert clip.played_at(1.0) is clip
    with pytest.raises(ValueError, match="speed must be positive"):
        clip.played_at(-1.0)


def test_frame_and_frame_at():
    clip = swaying_clip()
    f = clip.frame(10)
    assert f.time == pytest.approx(0.2)
    np.testing.assert_allclose(f.body_pos, clip.body_pos[10])
    g = clip.frame_at(0.21)
    np.testing.assert_allclose(g.root_pos, 0.5 * (clip.root_pos[10] + clip.root_pos[11]), atol=1e-12)
    assert clip.frame(-1).time == pytest.approx(clip.duration)
    assert clip.frame_at(99.0).time == 99.0 and np.allclose(clip.frame_at(99.0).root_pos, clip.root_pos[-1])


def test_slicing_and_time_slice():
    clip = swaying_clip(seconds=2.0, fps=50.0)
    part = clip[10:60]
    assert part.num_frames == 50
    np.testing.assert_allclose(part.joint_pos, clip.joint_pos[10:60])
    assert clip.time_slice(0.5, 1.0).num_frames == 26
    with pytest.raises(ValueError):
        clip[5:5]
    with pytest.raises(TypeError):
        clip[::2]


def test_mirror_reflects_body_positions_through_the_sagittal_plane():
    clip = swaying_clip()
    mirrored = clip.mirrored()
    partner = [BODY_NAMES.index(n.replace("left_", "@").replace("right_", "left_").replace("@", "right_")) for n in BODY_NAMES]
    expected = clip.body_pos[:, partner] * np.array([1.0, -1.0, 1.0])
    # the G1's left and right link offsets agree to a tenth of a millimetre
    assert np.abs(mirrored.body_pos - expected).max() < 1e-3
    np.testing.assert_allclose(mirrored.mirrored().joint_pos, clip.joint_pos)


def test_concatenate_aligns_position_and_heading():
    a = swaying_clip(seconds=1.0)
    b = swaying_clip(seconds=1.0).transformed(np.array([5.0, -3.0, 0.0]), yaw=2.0)
    joined = concatenate([a, b])
    assert joined.num_frames == a.num_frames + b.num_frames
    k = a.num_frames
    assert np.linalg.norm(joined.root_pos[k, :2] - a.root_pos[-1, :2]) < 1e-9
    assert abs(rot.quat_yaw(joined.root_quat[k]) - rot.quat_yaw(a.root_quat[-1])) < 1e-9
    with pytest.raises(ValueError):
        concatenate([])


def test_invalid_clips_are_refused():
    with pytest.raises(ValueError, match="fps"):
        MotionClip(fps=0, root_pos=np.zeros((2, 3)), root_quat=np.tile([1.0, 0, 0, 0], (2, 1)), joint_pos=np.zeros((2, 29)))
    with pytest.raises(ValueError, match="joint_pos"):
        MotionClip(fps=30, root_pos=np.zeros((2, 3)), root_quat=np.tile([1.0, 0, 0, 0], (2, 1)), joint_pos=np.zeros((2, 28)))
    with pytest.raises(ValueError, match="NaN"):
        MotionClip(fps=30, root_pos=np.full((2, 3), np.nan), root_quat=np.tile([1.0, 0, 0, 0], (2, 1)), joint_pos=np.zeros((2, 29)))
