"""Sequence filtering, clock mapping, the FIFO / zero-order hold, the fixed-rate clock and the supervisor, on synthetic time."""

import time

import numpy as np
import pytest

from omniclone.embodiment import DEFAULT_JOINT_POS
from omniclone.sim import G1Sim
from omniclone.teleop import sequence as seq
from omniclone.runtime.frame_buffer import BufferTick, FrameBuffer, FrameStamps
from omniclone.runtime.clock import ClockMap, clock_domain_id
from omniclone.runtime.rate import FixedRateClock
from omniclone.runtime.supervisor import SAFE_HOLD, TRACKING, ReferenceSupervisor, SupervisorConfig
from tests.helpers import swaying_clip

MS = 1_000_000


def test_sequence_filter_says_why():
    f = seq.SequenceFilter()
    assert [f.check(1, s, t * MS) for s, t in ((10, 0), (11, 20), (13, 40))] == [seq.ACCEPT] * 3
    assert f.check(1, 12, 41 * MS) == seq.OUT_OF_ORDER
    assert f.check(1, 11, 42 * MS) == seq.DUPLICATE
    assert f.check(2, 100, 100 * MS) == seq.BUSY  # session 1 sent 60 ms ago: it still holds the stream
    assert f.check(2, 5, 300 * MS) == seq.ACCEPT and f.session == 2  # silent for the takeover time: any numbering takes over
    assert f.check(1, 13, 600 * MS) == seq.OLD_SESSION  # a remembered session replayed
    assert f.check(1, 14, 600 * MS) == seq.ACCEPT  # ... and coming back above its newest


def test_sequence_jumps_are_bounded_by_the_time_since_the_newest_frame():
    f = seq.SequenceFilter(policy=seq.SequencePolicy(max_jump=256, max_rate_hz=2000.0))
    assert f.check(1, 1000, 0) == seq.ACCEPT
    assert f.check(1, 2**64 - 1, 20 * MS) == seq.JUMP  # refused, and nothing changed:
    assert f.check(1, 1001, 20 * MS) == seq.ACCEPT
    assert f.check(1, 1001 + 256 + 40 + 1, 40 * MS) == seq.JUMP  # 256 + 2000/s x 20 ms
    assert f.check(1, 1001 + 256 + 40, 40 * MS) == seq.ACCEPT
    assert f.check(1, 1297 + 2000 * 60, 60_040 * MS) == seq.ACCEPT  # a minute of loss at 2 kHz: still the same sender


def test_no_single_datagram_locks_out_a_later_sender():
    f = seq.SequenceFilter()
    assert f.check(0xFFFFFFFF, 2**64 - 1, 0) == seq.ACCEPT  # an extreme first packet takes a free stream...
    assert f.check(7, 1_700_000_000_000_000, 100 * MS) == seq.BUSY
    assert f.check(7, 1_700_000_000_000_001, 201 * MS) == seq.ACCEPT  # ... for the takeover time only
    assert f.check(9, 0, 210 * MS) == seq.BUSY  # nor can another packet take it from a live sender
    assert f.check(0xFFFFFFFF, 0, 210 * MS) == seq.OLD_SESSION
    for t in range(1, 50):
        assert f.check(7, 1_700_000_000_000_001 + t, (201 + 20 * t) * MS) == seq.ACCEPT


def test_clock_map_exact_on_one_machine_and_fastest_path_across():
    m = ClockMap(window_s=1.0)
    m.observe(clock_domain_id(), 1000 * MS, 1003 * MS)
    m.observe(clock_domain_id(), 1020 * MS, 1021 * MS)
    assert m.same_domain and m.account_local(5) == 5 and m.offset_ns == 1 * MS
    other = ClockMap(window_s=1.0)
    for k, delay in enumerate([30, 12, 25, 18]):
        other.observe(clock_domain_id() ^ 1, 5_000 * MS + k * 20 * MS, k * 20 * MS + delay * MS)
    assert not other.same_domain and other.offset_ns == -5_000 * MS + 12 * MS
    other.observe(clock_domain_id() ^ 1, 5_000 * MS + 2_000 * MS, 2_000 * MS + 15 * MS)  # old minimum expired
    assert other.offset_ns == -5_000 * MS + 15 * MS


def _frames(n):
    clip = swaying_clip(seconds=n / 50)
    return [clip.frame(i, with_bodies=False) for i in range(n)]


def test_fifo_fixed_delay_zero_order_hold_skip_and_lookahead():
    frames = _frames(12)
    buf = FrameBuffer(depth=3, period_s=0.02)  # 40 ms deliberate delay
    assert buf.delay_ns == 40 * MS
    released = []

    def push(i, arrive_ms):
        buf.push(i, 1, frames[i], capture_local_ns=i * 20 * MS, stamps=FrameStamps(buffered=arrive_ms * MS))

    for i in range(4):
        push(i, i * 20 + 1)
    t = buf.tick(65 * MS, horizon=2)  # due: captures <= 25 ms -> frames 0 and 1; 0 is skipped
    assert t.fresh and t.current.sequence == 1 and t.skipped == 1 and t.depth == 2
    assert t.lookahead[0] is frames[2] and t.lookahead[1] is frames[3]
    released.append(t.current.sequence)
    # frames 4 and 5 are lost; ticks keep holding frame 3 once it has been released
    for now in (85, 105, 125, 145):
        t = buf.tick(now * MS, horizon=1)
        released.append(t.current.sequence)
    assert released == [1, 2, 3, 3, 3] and buf.counters.held == 2
    assert t.lookahead == [frames[3]]  # nothing queued: the look-ahead repeats the last frame
    # a burst after a stall: 6..9 arrive together; the newest due one is tracked at once
    for i in range(6, 10):
        push(i, 190)
    t = buf.tick(205 * MS)
    assert t.current.sequence == 8 and t.skipped == 2 and t.current.stamps.released == 205 * MS
    assert buf.counters.pushed == 8 and buf.counters.released == 4 and buf.counters.skipped == 3 and len(buf) == 1


def test_fifo_capacity_bounds_the_queue():
    frames = _frames(5)
    buf = FrameBuffer(depth=1, period_s=0.02, capacity=3)
    for i in range(5):
        buf.push(i, 1, frames[i], 10**12, FrameStamps())  # far in the future
    assert len(buf) == 3 and buf.counters.overflow == 2
    assert buf.tick(0).current is None and buf.counters.empty == 1


@pytest.mark.realtime
def test_fixed_rate_clock_keeps_absolute_deadlines_and_counts_overruns():
    clock = FixedRateClock(100.0)
    ticks = [clock.wait() for _ in range(10)]
    assert [t.deadline_ns - clock.start_ns for t in ticks] == [k * 10 * MS for k in range(10)]
    assert all(0 <= t.lateness_ns < 10 * MS for t in ticks)
    time.sleep(0.025)  # the loop's work overran by two periods
    late = clock.wait()
    assert late.missed >= 1 and clock.overruns == 1 and 0 <= late.lateness_ns < 10 * MS
    nxt = clock.wait()
    assert nxt.index == late.index + 1 and nxt.lateness_ns < 10 * MS


def test_supervisor_ramps_in_goes_to_safe_hold_and_resumes():
    sim = G1Sim()
    state = sim.reset()
    cfg = SupervisorConfig(stale_timeout_s=0.2, safe_hold="stand", ramp_s=0.1)
    sup = ReferenceSupervisor(cfg, state)
    frames = _frames(60)
    from omniclone.runtime.frame_buffer import BufferedFrame

    def tick(i, fresh=True):
        return BufferTick(BufferedFrame(i, 1, frames[i], 0), fresh, 0, [], 0)

    empty = BufferTick(None, False, 0, [], 0)
    np.testing.assert_allclose(sup.step(0, empty, None, state)[0].joint_pos, DEFAULT_JOINT_POS)
    outs = [sup.step(k * 20 * MS, tick(k), k * 20 * MS, state)[0].joint_pos for k in range(10)]
    assert sup.mode == TRACKING
    steps = np.abs(np.diff(np.array(outs), axis=0)).max()
    assert steps < 0.05  # a smooth ramp into the stream (the stream itself moves < 0.02 rad per frame)
    np.testing.assert_array_equal(outs[-1], frames[9].joint_pos)  # ramp over: the frame itself
    last_accept = 9 * 20 * MS
    k = 10
    while sup.mode == TRACKING:
        out = sup.step(k * 20 * MS, tick(9, fresh=False), last_accept, state)[0]
        k += 1
    assert sup.mode == SAFE_HOLD and (k - 1) * 20 * MS - last_accept > 0.2e9
    for _ in range(10):
        out = sup.step(k * 20 * MS, tick(9, fresh=False), last_accept, state)[0]
        k += 1
    np.testing.assert_allclose(out.joint_pos, DEFAULT_JOINT_POS)  # ramped to the standing pose
    out = sup.step(k * 20 * MS, tick(30), k * 20 * MS, state)[0]
    assert sup.mode == TRACKING and [c.new for c in sup.changes] == [TRACKING, SAFE_HOLD, TRACKING]
    assert np.abs(out.joint_pos - DEFAULT_JOINT_POS).max() < 0.05  # resuming ramps too
    with pytest.raises(ValueError, match="safe hold"):
        SupervisorConfig(safe_hold="drop")


def test_after_an_episode_reset_the_supervisor_ramps_from_the_new_pose_on_the_robot_clock():
    from omniclone.motion.frame import ReferenceFrame
    from omniclone.runtime.frame_buffer import BufferedFrame

    sim = G1Sim()
    state = sim.reset()
    sup = ReferenceSupervisor(SupervisorConfig(stale_timeout_s=5.0, ramp_s=0.1), state)
    frames = _frames(20)
    tick = lambda i: BufferTick(BufferedFrame(i, 1, frames[i], 0), True, 0, [], 0)  # noqa: E731
    for k in range(10):  # tracking the stream, the first ramp over
        sup.step(k * 20 * MS, tick(k), k * 20 * MS, state, ramp_ns=k * 20 * MS)
    np.testing.assert_array_equal(sup.step(10 * 20 * MS, tick(10), 10 * 20 * MS, state, ramp_ns=10 * 20 * MS)[0].joint_pos, frames[10].joint_pos)
    crouched = DEFAULT_JOINT_POS.copy()
    crouched[[3, 9]] += 0.4  # both knees
    reset = sim.reset(ReferenceFrame(0.0, np.array([0.5, 0.0, 0.7]), np.array([1.0, 0, 0, 0]), crouched, np.zeros(29), np.zeros(3), np.zeros(3)))
    robot_t0 = 7_000 * MS  # the robot's clock after the reset, unrelated to the wall clock
    sup.restart_from(robot_t0, reset)
    wall = 60_000 * MS  # a minute of wall time later: the ramp runs on the robot's clock, so it has not begun
    first = sup.step(wall, tick(11), wall, reset, ramp_ns=robot_t0)[0]
    np.testing.assert_allclose(first.joint_pos, crouched, atol=1e-12)  # it starts at the pose the robot was put in
    np.testing.assert_allclose(first.root_pos, [0.5, 0.0, 0.7], atol=1e-12)
    half = sup.step(wall + 50 * MS, tick(12), wall, reset, ramp_ns=robot_t0 + 50 * MS)[0]
    np.testing.assert_allclose(half.joint_pos, 0.5 * crouched + 0.5 * frames[12].joint_pos, atol=1e-9)  # smoothstep(0.5) = 0.5
    done = sup.step(wall + 20 * MS, tick(13), wall, reset, ramp_ns=robot_t0 + 100 * MS)[0]
    np.testing.assert_array_equal(done.joint_pos, frames[13].joint_pos)
    assert sup.mode == TRACKING and [c.new for c in sup.changes] == [TRACKING]


def test_receiver_fills_what_the_sender_left_out():
    """Frames sent without velocities or body poses get them: differences of consecutive frames, and FK equal to the clip's."""
    from omniclone.teleop.receiver import Receiver, ReceiverConfig
    from omniclone.teleop.wire import PacketMeta, encode

    clip = swaying_clip(seconds=0.5)
    buf = FrameBuffer(depth=1)
    rx = Receiver(ReceiverConfig(listen=("127.0.0.1", 0)), buf)  # never opened: datagrams are handed in directly
    for i in (4, 5):
        meta = PacketMeta(9, clock_domain_id(), 100 + i, i * 20 * MS, i * 20 * MS, i * 20 * MS)
        assert rx.handle(encode(clip.frame(i), meta, velocities=False, bodies=False), ("127.0.0.1", 1), i * 20 * MS + MS) == seq.ACCEPT
    f = buf.tick(10**12).current.frame
    np.testing.assert_allclose(f.body_pos, clip.body_pos[5], atol=1e-5)
    np.testing.assert_allclose(np.abs(np.sum(f.body_quat * clip.body_quat[5], axis=1)), 1.0, atol=1e-6)
    np.testing.assert_allclose(f.joint_vel, (clip.joint_pos[5] - clip.joint_pos[4]) * 50, atol=1e-3)
    np.testing.assert_allclose(f.root_lin_vel, (clip.root_pos[5] - clip.root_pos[4]) * 50, atol=1e-3)
    assert abs(f.root_ang_vel[2] - 0.3) < 1e-3  # swaying_clip turns at 0.3 rad/s


def test_a_realtime_sending_loop_gives_the_main_thread_its_scheduling_back():
    import os

    from omniclone.runtime.rate import current_scheduling
    from omniclone.teleop.sender import Sender, stream
    from omniclone.teleop.sources import MotionSource

    if not hasattr(os, "sched_getscheduler"):
        pytest.skip("no POSIX scheduling on this platform")
    before = current_scheduling()
    seen = []

    class Watch(Sender):
        def send(self, frame, t_capture_ns, t_retargeted_ns=None):
            seen.append(os.sched_getscheduler(0))
            return super().send(frame, t_capture_ns, t_retargeted_ns)

    sender = Watch(("127.0.0.1", 9))  # discard port: nothing needs to listen
    report = stream(MotionSource(swaying_clip(seconds=1.0), 50.0), sender, rate_hz=50.0, duration_s=0.2, realtime=True)
    sender.close()
    assert report.frames >= 5
    if report.priority.startswith("SCHED_FIFO"):  # where permitted, the loop ran real-time ...
        assert set(seen) == {os.SCHED_FIFO}
    assert current_scheduling() == before  # ... and the thread is back to what it was
