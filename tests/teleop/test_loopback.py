"""The real link over loopback sockets: exact frames on a clean link; under loss, duplication, reordering, delay,
jitter and garbage the loop keeps its period, holds the last good frame, and its counters match what the relay did."""

import numpy as np
import pytest

from omniclone.embodiment import DEFAULT_JOINT_POS
from omniclone.runtime.safety import TargetLimits
from omniclone.teleop.faults import FaultConfig
from omniclone.runtime.supervisor import SAFE_HOLD, TRACKING, SupervisorConfig
from tests.teleop.pipeline import PERIOD_NS, run_pipeline

pytestmark = pytest.mark.realtime  # wall-clock timing of a loop: runs alone, after the parallel part


def _check_targets_follow_frames_or_hold(p):
    """Every tick's controller targets (joint replay: the reference joints) are either the joints of the frame released
    at it, or exactly the previous tick's; what reached the robot is those within the target limits."""
    tracked = [r for r in p.server.history if r.mode == TRACKING]
    assert tracked, "never tracked"
    limits = TargetLimits()
    for r in tracked:
        assert np.all((r.joint_targets >= limits.lower) & (r.joint_targets <= limits.upper))
    prev = None
    sequences = []
    for r in tracked:
        if r.fresh:
            np.testing.assert_array_equal(r.controller_targets, p.sender.joints[r.sequence])
            sequences.append(r.sequence)
        elif prev is not None and prev.mode == TRACKING:
            np.testing.assert_array_equal(r.controller_targets, prev.controller_targets)  # zero-order hold
            assert r.sequence == prev.sequence
        prev = r
    assert all(b > a for a, b in zip(sequences, sequences[1:])), "frames went backwards"
    return sequences


def _check_period(p, seconds):
    r = p.report
    assert r["overruns"] == 0 and r["missed_deadlines"] == 0
    ticks = [h.index for h in p.server.history]
    assert ticks == list(range(ticks[0], ticks[0] + len(ticks)))  # no deadline skipped
    assert len(ticks) == pytest.approx(seconds * 50, abs=2)
    lateness = np.array([h.woke_ns - h.deadline_ns for h in p.server.history])
    assert lateness.min() >= 0 and lateness.max() < PERIOD_NS


def test_clean_link_delivers_every_frame_exactly_with_the_fifo_delay():
    p = run_pipeline(2.0, phase_ms=7.0, tail_s=0.7, phase_lock=False)
    r = p.report
    _check_period(p, 3.3)
    assert r["receiver"]["accepted"] == p.sent.frames == r["receiver"]["datagrams"] > 90
    assert r["receiver"]["rejected"] == 0 and r["controller_errors"] == 0
    sequences = _check_targets_follow_frames_or_hold(p)
    assert len(sequences) >= p.sent.frames - 3  # each frame reaches its own PD target (a few at the end may not)
    lat = r["latency"]
    # captured 7 ms after a server tick, due 20 ms later, released at the tick after: 33 ms to the PD target
    assert 31.0 < lat["end_to_end_p50_ms"] < 37.0 and lat["end_to_end_max_ms"] < 45.0
    assert lat["overhead_p50_ms"] < 5.0 and r["latency_exact_clock"]
    modes = [c["new"] for c in r["mode_changes"]]
    assert modes == [TRACKING, SAFE_HOLD]  # the stream ended: stale timeout, safe hold


def test_phase_lock_moves_the_ticks_to_just_after_frames_fall_due():
    p = run_pipeline(3.0, phase_ms=7.0, tail_s=0.7)
    r = p.report
    _check_period(p, 4.3)
    sequences = _check_targets_follow_frames_or_hold(p)
    # each frame falls due 7 ms after a tick and waited 13 ms for the next; 9 ms later, ticks land 2 ms after it
    assert 7.5 < r["phase_lock"]["total_shift_ms"] < 10.5
    assert r["phase_lock"]["acquisitions"] == 1  # the stream's first on-time frame set the phase in one move
    periods = np.diff([h.deadline_ns for h in p.server.history]) / 1e6
    moved = np.abs(periods - 20.0) > 0.25 + 1e-6
    assert moved.sum() == 1 and 7.5 < periods[moved][0] - 20.0 < 10.5  # that one move; otherwise 0.25 ms at most
    # Scheduled instants, free of the machine's load: each frame's release tick against its capture and due instant
    fifo_ms = 20.0
    fresh = {h.sequence: h for h in p.server.history if h.fresh and h.sequence is not None}
    released = {s: h.deadline_ns for s, h in fresh.items()}
    first = min(p.sender.captured_ns)
    locked = [s for s in released if s > first]  # the first frame, before the acquisition, waited 13 ms
    waits = np.array([(released[s] - p.sender.captured_ns[s]) / 1e6 - fifo_ms for s in locked])
    assert 1.5 < np.median(waits) < 3.0  # the ticks are scheduled 2 ms (the target margin) after frames fall due
    assert all(fresh[s].woke_ns >= p.sender.captured_ns[s] + fifo_ms * 1e6 for s in fresh)  # never released early
    # A frame captured on time always makes the tick just after it falls due; the 2 ms margin cannot absorb a sender
    # that woke later than that (a loaded machine), nor the acquisition's one lengthened period, nor the stream's end.
    late = p.capture_lateness_ns()
    last = max(p.sender.captured_ns)
    unexplained = [s for s in p.sender.captured_ns if s not in released and late[s] < 1_000_000 and s != first + 1 and s < last - 2]
    assert unexplained == [], f"frames captured on time that missed their tick: {unexplained}"
    lat = r["latency"]
    assert lat["end_to_end_p50_ms"] < 27.0  # 20 ms FIFO + ~2 ms + the loop's work; 33 ms without the phase lock


def test_faulty_link_never_misses_a_period_and_counts_what_happened():
    faults = FaultConfig(loss=0.3, duplicate=0.1, reorder=0.1, delay_s=0.005, jitter_s=0.095, garbage_every_s=0.25, garbage_burst=4, seed=3)
    p = run_pipeline(3.0, faults=faults, supervisor=SupervisorConfig(stale_timeout_s=0.5, ramp_s=0.0), tail_s=0.8)
    _check_period(p, 4.4)
    r, rx, relay = p.report, p.report["receiver"], p.relay.counters
    assert r["controller_errors"] == 0
    # every datagram the relay delivered arrived and was judged once
    assert rx["datagrams"] == relay.forwarded + relay.malformed
    wire_rejected = sum(v for k, v in rx.items() if k.startswith("wire_"))
    assert wire_rejected == relay.malformed > 20
    assert rx["wire_nonfinite"] == relay.garbage["nonfinite"] and rx["wire_version"] == relay.garbage["version"]
    # random garbage shorter than a header fails on its size before its magic
    assert rx["wire_size"] == relay.garbage["truncated"] + relay.garbage["oversized"] + relay.garbage["magic"] - rx["wire_magic"]
    assert rx["accepted"] + rx["duplicate"] + rx["out_of_order"] == relay.forwarded
    assert rx["duplicate"] >= 1 and rx["out_of_order"] >= 1 and rx["old_session"] == 0 and rx["address"] == 0
    unique_delivered = relay.received - relay.dropped
    assert rx["accepted"] <= unique_delivered
    assert 0.2 < relay.dropped / relay.received < 0.4
    assert r["buffer"]["held"] > 10  # losses and late packets were bridged by holding the last frame
    sequences = _check_targets_follow_frames_or_hold(p)
    assert len(sequences) > 0.25 * p.sent.frames  # with jitter of 5 periods, many frames arrive overtaken
    modes = [c["new"] for c in r["mode_changes"]]
    assert modes[0] == TRACKING and modes[-1] == SAFE_HOLD


def test_blackout_goes_to_safe_hold_and_resumes():
    faults = FaultConfig(blackouts=((0.8, 1.8),), seed=1)
    p = run_pipeline(3.0, faults=faults, supervisor=SupervisorConfig(stale_timeout_s=0.3, safe_hold="stand", ramp_s=0.2), tail_s=0.0)
    _check_period(p, 3.6)
    changes = p.report["mode_changes"]
    assert [c["new"] for c in changes][:3] == [TRACKING, SAFE_HOLD, TRACKING]
    went_stale = (changes[1]["time_ns"] - changes[0]["time_ns"]) / 1e9
    assert 0.8 + 0.3 - 0.1 < went_stale < 0.8 + 0.3 + 0.2  # the stale timeout after the last packet
    hold = [h for h in p.server.history if h.mode == SAFE_HOLD and h.woke_ns > changes[1]["time_ns"] + 0.3e9 and h.woke_ns < changes[2]["time_ns"]]
    assert len(hold) > 10
    for h in hold:  # ramp finished: PD to the default standing pose (the torque limit takes a fallen robot there gradually)
        np.testing.assert_allclose(h.controller_targets, DEFAULT_JOINT_POS, atol=1e-12)
    assert p.report["mode"] == TRACKING
