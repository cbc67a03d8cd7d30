"""omniclone_teleop: a motion file played in real time, looped with its heading carried over; clear source errors."""

import numpy as np
import pytest

from omniclone import rotations as rot
from omniclone.collect import OmniCloneTeleop, OmniCloneTeleopConfig
from omniclone.collect.frame_sources import FrameSourceError, MotionFileSource, live_source, make_frame_source
from omniclone.collect.layout import parse_action
from omniclone.motion import save_motion
from omniclone.teleop import udp_frame_source  # noqa: F401  (registers frame source "udp")
from tests.helpers import swaying_clip


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_motion_source_plays_in_real_time_and_loops_with_heading():
    clip = swaying_clip(seconds=2.0, yaw_rate=0.3)
    clock = FakeClock()
    src = MotionFileSource(clip, loop=True, speed=1.0, clock=clock)
    assert src.latest() is None
    src.start()
    try:
        clock.t += 0.5
        f = src.latest()
        np.testing.assert_allclose(f.joint_pos, clip.frame_at(0.5).joint_pos)
        assert rot.quat_yaw(f.root_quat) == pytest.approx(0.3 * 0.5, abs=1e-6)  # heading relative to the clip's start
        clock.t += 2.0  # 2.5 s: second pass, 0.5 s in, one pass of heading (0.6 rad) ahead
        f = src.latest()
        np.testing.assert_allclose(f.joint_pos, clip.frame_at(0.5).joint_pos)
        assert rot.quat_yaw(f.root_quat) == pytest.approx(0.6 + 0.15, abs=1e-6)
    finally:
        src.stop()  # a started source stays registered for robot loops in this process (live_source) until stopped
    assert live_source() is None


def test_teleop_actions_are_valid_robot_commands(tmp_path):
    path = tmp_path / "sway.npz"
    save_motion(swaying_clip(seconds=1.0), path)
    teleop = OmniCloneTeleop(OmniCloneTeleopConfig(motion=str(path)))
    teleop.connect()
    try:
        action = teleop.get_action()
        command = parse_action(action)
        assert set(action) == set(teleop.action_features)
        np.testing.assert_allclose(command.hand_pos, 0.0)
        assert np.linalg.norm(command.waist_quat) == pytest.approx(1.0)
    finally:
        teleop.disconnect()


def test_frame_source_errors_are_clear(tmp_path):
    with pytest.raises(FrameSourceError, match="no such file"):
        make_frame_source(OmniCloneTeleopConfig(motion=str(tmp_path / "missing.npz")))
    with pytest.raises(FrameSourceError, match="requires authenticated packets but no key"):
        make_frame_source(OmniCloneTeleopConfig(source="udp", listen="0.0.0.0:0"))
    with pytest.raises(FrameSourceError, match="teleop.listen"):
        make_frame_source(OmniCloneTeleopConfig(source="udp", listen="nonsense"))
    with pytest.raises(FrameSourceError, match="must be one of"):
        make_frame_source(OmniCloneTeleopConfig(source="carrier-pigeon"))
    with pytest.raises(ValueError, match="speed"):
        OmniCloneTeleopConfig(speed=0)


def test_udp_source_without_its_registration_says_what_registers_it():
    import subprocess
    import sys

    code = ("from omniclone.collect import OmniCloneTeleopConfig\n"
            "from omniclone.collect.frame_sources import make_frame_source\n"
            "make_frame_source(OmniCloneTeleopConfig(source='udp'))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode != 0 and "omniclone.teleop.udp_frame_source is imported" in result.stderr, result.stderr[-1500:]


def test_udp_source_delivers_sent_frames_and_stands_when_the_stream_stops():
    import time

    from omniclone.embodiment import DEFAULT_JOINT_POS
    from omniclone.teleop.sender import Sender
    from tests.helpers import swaying_clip

    teleop = OmniCloneTeleop(OmniCloneTeleopConfig(source="udp", listen="127.0.0.1:0", stale_timeout_s=0.3, first_frame_timeout_s=0))
    teleop.connect()
    try:
        port = teleop.source.receiver.address[1]
        with pytest.raises(TimeoutError, match="has not delivered a frame"):
            teleop.get_action()
        clip = swaying_clip(seconds=1.0)
        sender = Sender(("127.0.0.1", port))
        from omniclone.runtime.clock import monotonic_ns

        for k in range(25):
            sender.send(clip.frame(k), monotonic_ns())
            time.sleep(0.02)
        time.sleep(0.06)  # the FIFO's deliberate two-frame delay
        command = parse_action(teleop.get_action())
        np.testing.assert_allclose(command.joint_pos, clip.joint_pos[24], atol=1e-5)  # float32 on the wire
        assert teleop.source.receiver.counters.accepted == 25
        time.sleep(0.4)  # past the stale timeout: the operator is gone
        command = parse_action(teleop.get_action())
        np.testing.assert_allclose(command.joint_pos, DEFAULT_JOINT_POS)
        assert teleop.source.stale_ticks >= 1
        sender.close()
    finally:
        teleop.disconnect()
