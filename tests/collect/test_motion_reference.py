"""omniclone_g1 following a motion file in the same process: the clip on the robot's own clock, placed at the robot,
with root translation and look-ahead (which a 47-value action cannot carry)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from omniclone import rotations as rot
from omniclone.collect import OmniCloneTeleop, OmniCloneTeleopConfig
from omniclone.collect.frame_sources import live_source
from omniclone.collect.layout import parse_action
from omniclone.motion import save_motion
from omniclone.sim import G1Sim, G1SimConfig
from tests.helpers import swaying_clip

HORIZON = 8


def _playing(tmp_path, clip, **options) -> OmniCloneTeleop:
    """The motion-file teleoperator playing `clip` (saved under tmp_path), connected."""
    path = tmp_path / "clip.npz"
    save_motion(clip, path)
    teleop = OmniCloneTeleop(OmniCloneTeleopConfig(motion=str(path), **options))
    teleop.connect()
    return teleop


def _state_at(base, t: float, x: float, y: float, yaw: float):
    return replace(base, time=t, root_pos=np.array([x, y, base.root_pos[2]]), root_quat=rot.yaw_to_quat(np.array(yaw)))


def test_followed_clip_is_placed_at_the_robot_advances_one_frame_per_tick_and_looks_ahead(tmp_path):
    teleop = _playing(tmp_path, swaying_clip(seconds=3.0, speed=0.5, yaw_rate=0.3))
    try:
        source = live_source()
        assert source is teleop.source
        provider = source.follow(ramp_s=0.0)
        clip = source.clip
        base = G1Sim(G1SimConfig(with_head=False)).reset(clip.frame(0))
        state = _state_at(base, 10.0, 1.0, -2.0, 0.7)  # the robot stands away from the clip's origin, turned
        provider.begin(state, np.zeros(12), HORIZON)
        placed = clip.placed_at(0, 1.0, -2.0, 0.7)
        for k in range(30):
            state = _state_at(base, 10.0 + 0.02 * k, 1.0, -2.0, 0.7)  # time only: the clip does not wait for the robot
            window = provider.reference(None, state, np.zeros(12), HORIZON)
            assert len(window) == HORIZON + 1
            for j in (0, 1, 4, 8):
                np.testing.assert_allclose(window[j].root_pos, placed.root_pos[k + j], atol=1e-9)
                np.testing.assert_allclose(window[j].joint_pos, placed.joint_pos[k + j], atol=1e-9)
            assert np.linalg.norm(window[0].root_lin_vel[:2]) == pytest.approx(0.5, rel=0.05)  # translation reaches the tracker
        np.testing.assert_allclose(placed.root_pos[0, :2], [1.0, -2.0], atol=1e-12)
        assert float(rot.quat_yaw(placed.root_quat[0])) == pytest.approx(0.7, abs=1e-9)
        command = parse_action(teleop.get_action())  # the action is what the robot tracked
        np.testing.assert_allclose(command.joint_pos, window[0].joint_pos, atol=1e-9)
        # an episode reset: the clip goes on from its next frame, placed where the reset robot stands
        provider.request_restart()
        state = _state_at(base, 11.0, -3.0, 4.0, -1.0)
        window = provider.reference(None, state, np.zeros(12), HORIZON)
        again = clip.placed_at(30, -3.0, 4.0, -1.0)
        np.testing.assert_allclose(window[0].root_pos[:2], again.root_pos[30, :2], atol=1e-6)
        np.testing.assert_allclose(window[0].joint_pos, clip.joint_pos[30], atol=1e-9)
    finally:
        teleop.disconnect()
    assert live_source() is None


def test_a_looped_clip_continues_where_its_last_pass_ended(tmp_path):
    teleop = _playing(tmp_path, swaying_clip(seconds=1.0, speed=0.5, yaw_rate=0.0), loop=True)
    try:
        provider = teleop.source.follow(ramp_s=0.0)
        clip = teleop.source.clip
        base = G1Sim(G1SimConfig(with_head=False)).reset(clip.frame(0))
        provider.begin(base, np.zeros(12), 0)
        xs = [provider.reference(None, replace(base, time=0.02 * k), np.zeros(12), 0)[0].root_pos[0] for k in range(3 * clip.num_frames)]
        assert xs[-1] > 2.5 * (clip.root_pos[-1, 0] - clip.root_pos[0, 0])  # three passes forward, not three times the same metre
        assert np.max(np.abs(np.diff(xs))) < 0.05  # no jump back at a pass boundary
    finally:
        teleop.disconnect()


def test_a_followed_clip_played_faster_advances_speed_frames_per_tick(tmp_path):
    teleop = _playing(tmp_path, swaying_clip(seconds=2.0, speed=0.5, yaw_rate=0.3), speed=2.0, loop=False)
    try:
        provider = teleop.source.follow(ramp_s=0.0)
        clip = teleop.source.clip
        base = G1Sim(G1SimConfig(with_head=False)).reset(clip.frame(0))
        provider.begin(base, np.zeros(12), HORIZON)
        placed = clip.placed_at(0, *base.root_pos[:2], float(rot.quat_yaw(base.root_quat)))
        for k in range(20):
            window = provider.reference(None, replace(base, time=0.02 * k), np.zeros(12), HORIZON)
            for j in (0, 2, 8):  # tick k and its look-ahead see the clip at twice the time: frame 2(k + j)
                np.testing.assert_allclose(window[j].joint_pos, clip.joint_pos[2 * (k + j)], atol=1e-9)
                np.testing.assert_allclose(window[j].root_pos, placed.root_pos[2 * (k + j)], atol=1e-9)
            assert np.linalg.norm(window[0].root_lin_vel[:2]) == pytest.approx(1.0, rel=0.05)  # twice the clip's 0.5 m/s
    finally:
        teleop.disconnect()


def test_the_ramp_into_a_followed_clip_starts_at_the_robots_pose_and_runs_on_its_clock(tmp_path):
    teleop = _playing(tmp_path, swaying_clip(seconds=3.0))
    try:
        provider = live_source().follow(ramp_s=0.1)
        clip = live_source().clip
        crouched = clip.frame(0)
        crouched.joint_pos = crouched.joint_pos.copy()
        crouched.joint_pos[[3, 9]] += 0.4  # both knees bent further than the clip's
        state = replace(G1Sim(G1SimConfig(with_head=False)).reset(crouched), time=5.0)
        provider.begin(state, np.zeros(12), HORIZON)
        first = provider.reference(None, state, np.zeros(12), HORIZON)[0]
        np.testing.assert_allclose(first.joint_pos, crouched.joint_pos, atol=1e-9)  # from the robot's pose, not the standing pose
        for k in range(1, 6):  # 0.1 s of the robot's clock later the ramp is over: the clip itself
            window = provider.reference(None, replace(state, time=5.0 + 0.02 * k), np.zeros(12), HORIZON)
        np.testing.assert_allclose(window[0].joint_pos, clip.joint_pos[5], atol=1e-9)
    finally:
        teleop.disconnect()
