"""The sender's sources: real-time playback of motion clips (looping seamlessly), and live retargeting
of a BVH clip and of a body-pose stream with the real streaming retargeter."""

import socket
import time

import numpy as np
import pytest

from omniclone.embodiment import joint_limits
from omniclone.motion import concatenate
from omniclone.retarget import StreamingRetargeter, encode_body_pose
from omniclone.motion.frame import ReferenceFrame
from omniclone.teleop import sources
from tests.helpers import swaying_clip


def test_motion_source_plays_in_real_time_and_loops_without_a_seam():
    clip = swaying_clip(seconds=1.0, fps=30.0)
    src = sources.MotionSource(clip, 50.0, loop=True)
    frames = [src.next_frame(k * 20_000_000) for k in range(3 * 50 + 1)]
    assert [f.capture_ns for f in frames[:3]] == [0, 20_000_000, 40_000_000]
    assert [f.frame.time for f in frames[:3]] == [0.0, 0.02, 0.04] and frames[-1].frame.time == pytest.approx(3.0)
    at50 = clip.resample(50.0)
    reference = concatenate([at50, at50, at50], align=True)  # keeps each seam's repeated pose; the source drops it
    for k in (10, 50, 51, 99, 100, 150):
        i = k + (k - 1) // 50 if k > 50 else k
        np.testing.assert_allclose(frames[k].frame.root_pos, reference.root_pos[i], atol=1e-12)
        np.testing.assert_allclose(frames[k].frame.body_pos, reference.body_pos[i], atol=1e-9)
        np.testing.assert_array_equal(frames[k].frame.joint_pos, reference.joint_pos[i])
    once = sources.MotionSource(clip, 50.0)
    assert sum(once.next_frame(0) is not None for _ in range(60)) == 51 and once.finished


def test_bvh_source_retargets_each_tick_at_the_sending_rate(shared_data):
    src = sources.BvhSource(shared_data / "bvh" / "01_01.bvh", 50.0)
    human = src.human
    ticks = int(50 * 1.0)  # one second of the clip
    out = [src.next_frame(k * 20_000_000) for k in range(ticks)]
    assert all(o is not None and isinstance(o.frame, ReferenceFrame) for o in out)
    assert all(o.retargeted_ns >= o.capture_ns for o in out)
    lim = joint_limits()
    joints = np.array([o.frame.joint_pos for o in out])
    assert np.all(joints >= lim.lower - 1e-6) and np.all(joints <= lim.upper + 1e-6)
    # the live retargeter, pushed the same human poses, gives what the source sent
    live = StreamingRetargeter(human.joint_names, skeleton=human.skeleton)
    for k in range(ticks):
        t = k / 50.0
        x = t * human.fps
        lo = int(np.floor(x))
        pose = (1 - (x - lo)) * human.positions[lo] + (x - lo) * human.positions[min(lo + 1, human.num_frames - 1)]
        expected = live.push(pose, (k + 1) / 50.0)
    np.testing.assert_allclose(out[-1].frame.joint_pos, expected.joint_pos, atol=1e-9)


def test_stream_source_takes_the_newest_sample_and_sends_nothing_without_one(shared_data):
    from omniclone.retarget import load_human_motion

    keypoints = load_human_motion(shared_data / "bvh" / "01_01.bvh").keypoints()  # what a body tracker reports
    src = sources.BodyStreamSource(("127.0.0.1", 0), 50.0)
    port = src.sock.getsockname()[1]
    assert src.next_frame(0) is None
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for k, frame in enumerate((200, 201)):
            pose = keypoints[frame]
            s.sendto(encode_body_pose(np.nan_to_num(pose), timestamp=k / 120.0, seq=k, valid=np.isfinite(pose).all(axis=1)), ("127.0.0.1", port))
        s.sendto(b"garbage", ("127.0.0.1", port))
        time.sleep(0.05)
        sample = src.next_frame(0)
    assert sample is not None and src.received == 2 and src.rejected == 1 and not src.finished
    assert np.all(np.isfinite(sample.frame.joint_pos))
    assert src.retargeter.stats.frames == 1  # the older sample was superseded, only the newest retargeted
    assert src.next_frame(0) is None
    src.close()
