"""The ramp's window blend: each frame of the look-ahead blended as one frame is, in one vectorised pass."""

from dataclasses import replace

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.frame_kinematics import FrameKinematics
from omniclone.runtime.reference import blend_window
from tests.helpers import swaying_clip


def _frame(clip, k: int):
    """Clip frame k with a head and hand command that move with k."""
    return replace(clip.frame(k), head_pos=np.array([0.01 * k, -0.02 * k]), hand_pos=np.linspace(0.0, 0.05 * k, 12))


def test_a_window_blend_is_the_midpoint_of_each_pair_with_fk_of_the_result():
    kin = FrameKinematics()
    clip = swaying_clip(seconds=1.0, yaw_rate=1.5)
    hold = _frame(clip, 0)
    target = [_frame(clip, k) for k in (20, 21, 23, 27)]
    out = blend_window([hold], target, 0.5, kin)  # a one-frame source is repeated over the window
    assert len(out) == 4
    for frame, b in zip(out, target):
        np.testing.assert_allclose(frame.joint_pos, 0.5 * (hold.joint_pos + b.joint_pos), atol=1e-12)
        np.testing.assert_allclose(frame.root_pos, 0.5 * (hold.root_pos + b.root_pos), atol=1e-12)
        np.testing.assert_allclose(frame.hand_pos, 0.5 * (hold.hand_pos + b.hand_pos), atol=1e-12)
        # the swaying clip only turns: halfway is half its yaw
        assert abs(rot.quat_yaw(frame.root_quat) - 0.5 * rot.quat_yaw(b.root_quat)) < 1e-9
        assert frame.time == b.time
        pos, quat = kin.body_poses(frame.root_pos, frame.root_quat, frame.joint_pos)
        np.testing.assert_allclose(frame.body_pos, pos, atol=1e-12)
        np.testing.assert_allclose(frame.body_quat, quat, atol=1e-12)
    assert [f is b for f, b in zip(blend_window([hold], target, 1.0, kin), target)] == [True] * 4
    assert [f is hold for f in blend_window([hold], target, 0.0, kin)] == [True] * 4


def test_a_window_with_missing_or_mismatched_fields_blends_each_frame_as_it_would_alone():
    kin = FrameKinematics()
    clip = swaying_clip(seconds=1.0)
    a = [_frame(clip, k) for k in range(3)]
    b = [_frame(clip, 10 + k) for k in range(3)]
    a[1] = replace(a[1], hand_pos=None)  # no hand command: b's is taken
    b[2] = replace(b[2], hand_pos=np.ones(6), head_pos=None)  # hands of another size: b's; no head on one side: the other's
    out = blend_window(a, b, 0.3, kin)
    for frame, x, y in zip(out, a, b):
        one = blend_window([x], [y], 0.3, kin)[0]
        for name in ("root_pos", "root_quat", "joint_pos", "joint_vel", "head_pos", "hand_pos", "body_pos"):
            np.testing.assert_allclose(getattr(frame, name), getattr(one, name), atol=1e-12, err_msg=name)
    np.testing.assert_array_equal(out[1].hand_pos, b[1].hand_pos)
    np.testing.assert_array_equal(out[2].hand_pos, np.ones(6))
    np.testing.assert_array_equal(out[2].head_pos, a[2].head_pos)
    np.testing.assert_allclose(out[0].hand_pos, 0.7 * a[0].hand_pos + 0.3 * b[0].hand_pos, atol=1e-12)
