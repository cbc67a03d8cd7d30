"""The sender's sources: real-time playback of motion clips (looping seamlessly), and the plumbing of the
live-retargeting sources (with a stand-in retargeter that only records what it is given: the real
retargeter is a separate component with its own tests)."""

import socket
import sys
import time
import types
from dataclasses import dataclass

import numpy as np
import pytest

from omniclone.motion import concatenate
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


@dataclass
class _Human:
    fps: float
    joint_names: list
    positions: np.ndarray


class _RecordingRetargeter:
    """Stands in for omniclone.retarget.StreamingRetargeter: records each push, returns a default-pose frame."""

    def __init__(self, joint_names, fps):
        self.joint_names, self.fps, self.pushed = joint_names, fps, []

    def push(self, positions, timestamp):
        self.pushed.append((np.array(positions), timestamp))
        return swaying_clip(seconds=0.1).frame(0)


@pytest.fixture
def fake_retargeter(monkeypatch):
    import omniclone.retarget as retarget

    t = np.arange(121) / 120.0
    human = _Human(120.0, ["hips", "head"], np.stack([np.stack([t, t, t], 1), np.stack([t, 2 * t, t], 1)], 1))
    monkeypatch.setattr(retarget, "StreamingRetargeter", _RecordingRetargeter, raising=False)
    monkeypatch.setattr(retarget, "load_human_motion", lambda path: human, raising=False)
    body_stream = types.ModuleType("omniclone.retarget.body_stream")
    body_stream.decode = lambda data: types.SimpleNamespace(joint_names=["hips", "head"], timestamp=1.5, positions=np.frombuffer(data, dtype="<f8").reshape(2, 3))
    monkeypatch.setitem(sys.modules, "omniclone.retarget.body_stream", body_stream)
    return human


def test_bvh_source_retargets_each_tick_at_the_sending_rate(fake_retargeter):
    src = sources.BvhSource("walk.bvh", 50.0)
    out = [src.next_frame(k) for k in range(60)]
    assert sum(o is not None for o in out) == 51 and src.finished  # 1 s of a 120 fps clip at 50 Hz
    pushed = src.retargeter.pushed
    assert src.retargeter.fps == 50.0 and src.retargeter.joint_names == ["hips", "head"]
    np.testing.assert_allclose(pushed[10][0][1], [0.2, 0.4, 0.2])  # the human pose at t = 0.2 s, interpolated
    assert all(isinstance(o.frame, ReferenceFrame) and o.retargeted_ns >= o.capture_ns for o in out if o)


def test_stream_source_takes_the_newest_sample_and_sends_nothing_without_one(fake_retargeter):
    src = sources.BodyStreamSource(("127.0.0.1", 0), 50.0)
    port = src.sock.getsockname()[1]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        assert src.next_frame(0) is None
        for k in (1.0, 2.0):
            s.sendto(np.full(6, k).astype("<f8").tobytes(), ("127.0.0.1", port))
        time.sleep(0.05)
        sample = src.next_frame(0)
    assert sample is not None and src.received == 2 and not src.finished
    assert len(src.retargeter.pushed) == 1 and np.all(src.retargeter.pushed[0][0] == 2.0)  # the older sample is superseded
    assert src.next_frame(0) is None
    src.close()


def test_missing_retargeter_is_a_clear_error(monkeypatch):
    import omniclone.retarget as retarget

    monkeypatch.delattr(retarget, "StreamingRetargeter", raising=False)
    with pytest.raises(sources.SourceUnavailableError, match="StreamingRetargeter"):
        sources.open_source("BVH", "walk.bvh", 50.0)
