"""Lock-step following a live stream: each tick waits for the stream's next frame, so a sender slower than the
loop (a starved operator) costs wall time, never held frames (real sockets, the simulated G1)."""

from __future__ import annotations

import random
import threading
import time

from omniclone.collect.command_buffer import CommandBuffer
from omniclone.collect.control_loop import ControlLoop, SampleQueue
from omniclone.controller.base import JointReplayController
from omniclone.runtime.safety import TargetLimits
from omniclone.runtime.sim_backend import SimBackend
from omniclone.teleop.sender import Sender
from omniclone.teleop.udp_frame_source import UdpFrameSource
from tests.helpers import swaying_clip

FRAMES = 60


def _lockstep_follower(stale_timeout_s: float):
    """A lock-step loop on the simulated G1 following a one-frame UDP FIFO, and a sender to it (not started)."""
    source = UdpFrameSource(("127.0.0.1", 0), key=None, buffer=1, stale_timeout_s=stale_timeout_s)
    address = source.open()
    backend = SimBackend(camera="none")
    backend.connect()
    samples = SampleQueue(lockstep=True)
    loop = ControlLoop(backend, JointReplayController(), CommandBuffer(), TargetLimits(), samples, lockstep=True,
                       follow=source.follow(ramp_s=0.0))
    return source, backend, samples, loop, Sender(address)


def _close(source, backend, loop, sender) -> None:
    loop.stop()
    source.stop()
    backend.disconnect()
    sender.close()


def test_a_lockstep_loop_waits_for_each_frame_of_a_slow_sender():
    source, backend, samples, loop, sender = _lockstep_follower(stale_timeout_s=5.0)
    clip = swaying_clip(seconds=FRAMES / 50 + 1)
    rng = random.Random(0)
    stop = threading.Event()

    def operator():  # like the scripted operator: one frame per robot tick seen, each after a 0-30 ms stall
        last = None
        sent = 0
        while not stop.is_set() and sent < FRAMES:
            state = loop.latest_state
            if state is not None and state is not last:
                last = state
                time.sleep(rng.uniform(0.0, 0.03))
                now = time.monotonic_ns()
                sender.send(clip.frame(sent + 1), now, now)
                sent += 1
            time.sleep(0.001)

    now = time.monotonic_ns()
    sender.send(clip.frame(0), now, now)
    try:
        loop.start()
        thread = threading.Thread(target=operator, daemon=True)
        thread.start()
        tracked = []
        while len(tracked) < FRAMES:
            sample = samples.next(timeout=5.0, complete_until=lambda: None)
            assert sample is not None, "the lock-step loop stalled"
            tracked.append(sample.command.joint_pos)
        stop.set()
        thread.join(timeout=2.0)
    finally:
        _close(source, backend, loop, sender)
    counters = source.buffer.counters
    # Every tick after the first released the frame the operator sent in answer to the tick before: none was held
    # or skipped, although the sender took up to 30 ms per frame against the loop's free-running lock-step ticks.
    assert counters.skipped == 0
    assert counters.held <= 1, counters  # at most the first tick, before the operator thread saw a state
    assert counters.released >= FRAMES


def test_after_an_episode_reset_the_first_tick_waits_for_the_streams_next_frame_and_drops_older_ones():
    import numpy as np

    from omniclone.collect.control_loop import LOCKSTEP_AHEAD, LOCKSTEP_FRAME_WAIT_S
    from omniclone.collect.omniclone_g1 import episode_start_pose

    source, backend, samples, loop, sender = _lockstep_follower(stale_timeout_s=30.0)
    clip = swaying_clip(seconds=2.0)

    def send(frame):
        now = time.monotonic_ns()
        sender.send(frame, now, now)

    try:
        send(clip.frame(0))
        loop.start()
        for k in range(1, 6):  # a few ticks of the first episode, a frame for each
            assert samples.next(timeout=5.0, complete_until=lambda: None) is not None
            send(clip.frame(k))
        deadline = time.monotonic() + 5.0
        while samples.complete_backlog(None) < LOCKSTEP_AHEAD and time.monotonic() < deadline:
            time.sleep(0.01)  # the loop runs ahead of this recorder, holding the last frame, until it waits for room
        stale = clip.frame(40)  # sent for the robot before the reset, still queued when it happens
        send(stale)
        time.sleep(0.1)
        assert len(source.buffer) == 1 and samples.complete_backlog(None) == LOCKSTEP_AHEAD
        ticks = loop.kernel.ticks
        assert loop.request_reset(lambda state, command: episode_start_pose("stand", state, command, at_origin=True))
        assert len(source.buffer) == 0  # what was queued before the reset is dropped
        time.sleep(2 * LOCKSTEP_FRAME_WAIT_S)
        assert loop.kernel.ticks == ticks  # the new episode's first tick still waits for the stream
        first = clip.frame(20)
        send(first)
        sample = samples.next(timeout=5.0, complete_until=lambda: None)
    finally:
        _close(source, backend, loop, sender)
    assert sample is not None
    np.testing.assert_allclose(sample.state.root_pos[:2], [0.0, 0.0], atol=1e-9)  # the reset pose, at the origin
    np.testing.assert_allclose(sample.command.joint_pos, first.joint_pos, atol=1e-9)  # it tracks the frame sent after the reset
    assert np.abs(sample.command.joint_pos - stale.joint_pos).max() > 0.05
