"""`--teleop.source=udp` with `omniclone_g1` in one process: the robot loop tracks the FIFO with its look-ahead,
so the tracker's observations are those `teleop serve` gives it for the same stream (real sockets, the simulated G1)."""

from __future__ import annotations

import numpy as np
import pytest

from omniclone.collect.command_buffer import CommandBuffer
from omniclone.collect.control_loop import ControlLoop, SampleQueue
from omniclone.collect.frame_sources import live_source
from omniclone.teleop.udp_frame_source import UdpFrameSource
from omniclone.controller.base import JointReplayController
from omniclone.controller.observations import observation_from_state, student_layout
from omniclone.runtime.safety import TargetLimits
from omniclone.runtime.sim_backend import SimBackend
from omniclone.teleop.sender import Sender, stream
from omniclone.teleop.sources import MotionSource
from omniclone.runtime.supervisor import SupervisorConfig
from tests.helpers import swaying_clip
from tests.teleop.pipeline import run_pipeline

pytestmark = pytest.mark.realtime

LAYOUT = student_layout()
BUFFER = 4  # frames: a released frame has 3 more queued behind it, so the look-ahead is real


class WindowRecorder(JointReplayController):
    horizon = LAYOUT.horizon

    def __init__(self) -> None:
        self.windows = []

    def act(self, state, reference):
        self.windows.append(reference)
        return super().act(state, reference)


def _robot_path(seconds: float) -> WindowRecorder:
    source = UdpFrameSource(("127.0.0.1", 0), key=None, buffer=BUFFER, stale_timeout_s=0.5)
    address = source.open()
    assert live_source() is source
    backend = SimBackend(camera="none")
    backend.connect()
    recorder = WindowRecorder()
    loop = ControlLoop(backend, recorder, CommandBuffer(), TargetLimits(), SampleQueue(), follow=source.follow(ramp_s=0.0))
    try:
        loop.start()
        motion = MotionSource(swaying_clip(seconds=3.0), 50.0, loop=True)
        stream(motion, Sender(address), rate_hz=50.0, duration_s=seconds)
        assert loop.last_command is not None
        np.testing.assert_array_equal(loop.last_command.joint_pos, source.latest().joint_pos)  # the action is what the loop tracked
    finally:
        loop.stop()
        source.stop()
        backend.disconnect()
    assert live_source() is None
    return recorder


def _by_current_frame(recorder: WindowRecorder) -> dict[float, list]:
    """Each window whose current frame is a stream frame, keyed by that frame's time (the last tick that tracked it)."""
    return {round(w[0].time, 6): w for w in recorder.windows if w[0].body_pos is not None and w[0].time > 0}


def test_the_robot_loop_gives_the_tracker_the_same_look_ahead_as_teleop_serve():
    served = WindowRecorder()
    run_pipeline(2.0, controller=served, buffer_frames=BUFFER, supervisor=SupervisorConfig(ramp_s=0.0), tail_s=0.0)
    robot = _robot_path(2.0)
    a, b = _by_current_frame(served), _by_current_frame(robot)
    common = sorted(set(a) & set(b))
    assert len(common) > 60
    state = SimBackend(camera="none")
    state.connect()
    standing = state.read_state()
    state.disconnect()
    frames_a = {round(f.time, 6): f for w in a.values() for f in w}
    deep = same = 0
    zero = np.zeros(29)
    for t in common:
        wa, wb = a[t], b[t]
        for f in wb:  # every frame the robot's tracker saw is the stream's frame as teleop serve's tracker saw it
            fa = frames_a.get(round(f.time, 6))
            if fa is not None:
                np.testing.assert_array_equal(f.joint_pos, fa.joint_pos)
                np.testing.assert_array_equal(f.body_pos, fa.body_pos)  # the receiver's FK, reused: not run again
        deep += len({f.time for f in wb}) >= 3
        # which queued frames a tick samples depends on where it falls against the arrivals (each path has its own
        # clock phase); where the windows are alike, the tracker's observation is exactly alike
        if [f.time for f in wa] == [f.time for f in wb]:
            same += 1
            np.testing.assert_array_equal(observation_from_state(LAYOUT, standing, wa, zero), observation_from_state(LAYOUT, standing, wb, zero))
    assert deep >= 0.8 * len(common), f"only {deep} of {len(common)} robot windows looked 2 frames ahead"
    # how many windows coincide is the two clocks' phase against the arrivals (31-60 of 95 seen): enough to compare
    assert same >= 15, f"only {same} of {len(common)} windows alike: too few to compare the observations"
