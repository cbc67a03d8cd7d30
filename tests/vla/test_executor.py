"""The receding-horizon executor: exact steps per chunk, time-indexed entry, blending, stale and bad chunks, holds."""

from __future__ import annotations

import numpy as np
import pytest

from omniclone.embodiment.g1 import DEFAULT_JOINT_POS
from omniclone.vla.executor import HOLDING, SAFE, TRACKING, ExecutorConfig
from tests.vla.helpers import RAMP_JOINT, Harness, ramp_chunk, ramp_value


@pytest.mark.parametrize(
    ("chunk", "exec_steps", "latency"),
    [(16, 8, 0), (16, 8, 1), (16, 8, 3), (16, 8, 7), (10, 4, 2), (24, 12, 6), (9, 8, 0), (16, 1, 0)],
)
def test_every_chunk_runs_exactly_the_configured_steps(chunk, exec_steps, latency):
    h = Harness(ExecutorConfig(chunk=chunk, exec_steps=exec_steps, latency_margin_steps=0 if latency == 0 else 1), latency)
    h.run(400)
    st = h.executor.stats
    done = [r for r in st.records if r.outcome == "executed"][:-1]  # the last one is still running
    assert len(done) >= 400 // exec_steps - 3
    assert all(r.executed == exec_steps for r in done), [r.executed for r in done]
    assert st.stale == st.invalid == st.errors == st.held_ticks == 0
    # each chunk is entered at the step for its own tick: i0 = the ticks it spent in flight and waiting
    assert all(r.first_step == r.start_tick - r.obs_tick for r in done)
    assert all(r.first_step + exec_steps <= chunk for r in done)


@pytest.mark.parametrize("latency", [0, 2, 5])
def test_reference_follows_absolute_time_without_jumping_back(latency):
    """Chunks predicted from older observations are entered at the current step: the ramp is tracked exactly."""
    h = Harness(ExecutorConfig(chunk=16, exec_steps=8, engage_steps=0), latency)
    h.run(200)
    q = h.joint()
    start = [r for r in h.executor.stats.records if r.outcome == "executed"][0].start_tick
    ticks = np.arange(start, 200)
    np.testing.assert_allclose(q[start:], [ramp_value(k) for k in ticks], atol=1e-12)
    assert np.all(np.diff(q[start:]) > 0)  # never a step back


def test_boundaries_cross_fade_over_the_overlap():
    """Each chunk disagrees with the last by 0.08 rad: the fade spreads the change, a hard switch jumps."""
    jump = 0.08

    def chunks(seq, obs_tick):
        return ramp_chunk(obs_tick, 16, offset=jump * (seq % 2))

    hard = Harness(ExecutorConfig(chunk=16, exec_steps=8, blend_steps=0, engage_steps=0), 2, chunks)
    soft = Harness(ExecutorConfig(chunk=16, exec_steps=8, engage_steps=0), 2, chunks)
    hard.run(160)
    soft.run(160)
    ramp_step = 0.25 * 0.02
    hard_steps = np.abs(np.diff(hard.joint()[20:]))
    soft_steps = np.abs(np.diff(soft.joint()[20:]))
    assert hard_steps.max() == pytest.approx(jump + ramp_step, abs=1e-9)
    # 2 ticks of latency + 1 of margin: each chunk is entered at step 3, so the old one still predicts
    # 16 - 3 - 8 = 5 of the next ticks and the fade spans those 5
    records = [r for r in soft.executor.stats.records if r.outcome == "executed"][2:]  # after the first two
    assert {r.blend for r in records} == {5}
    # smoothstep over K ticks: the steepest step is 1.5 / (K + 1) of the jump, plus the ramp's own motion
    assert soft_steps.max() < jump * 1.5 / 6 + ramp_step + 1e-9
    # and the fade ends on the new chunk: after the blend the reference equals it exactly
    rec = records[5]
    k = rec.start_tick + rec.blend
    assert soft.joint()[k] == pytest.approx(ramp_value(k) + jump * (rec.seq % 2), abs=1e-12)


def test_first_chunk_engages_gradually_from_where_the_robot_stands():
    h = Harness(ExecutorConfig(chunk=16, exec_steps=8, engage_steps=25), 1, lambda seq, t: ramp_chunk(t, 16, offset=0.5))
    h.run(60)
    q = h.joint()
    first = h.executor.stats.records[0].start_tick
    assert q[0] == pytest.approx(DEFAULT_JOINT_POS[RAMP_JOINT])  # holding the measured pose before the first chunk
    # smoothstep over 25 ticks toward a target 0.5 rad away that itself moves on with the ramp
    distance = ramp_value(first + 25) + 0.5 - q[0]
    assert np.abs(np.diff(q)).max() < distance * 1.5 / 26 + 0.25 * 0.02
    assert q[first + 30] == pytest.approx(ramp_value(first + 30) + 0.5, abs=1e-12)


def test_stale_chunks_are_skipped_and_the_robot_holds():
    h = Harness(ExecutorConfig(chunk=16, exec_steps=8), 20)  # every chunk arrives 20 ticks after its observation
    h.run(150)
    st = h.executor.stats
    assert st.stale == st.received >= 6 and st.executed_chunks == 0
    assert h.executor.mode == "waiting"
    np.testing.assert_allclose(h.joint(), DEFAULT_JOINT_POS[RAMP_JOINT])  # never moved


def test_a_late_chunk_runs_what_it_has_left_and_the_loop_holds_between():
    h = Harness(ExecutorConfig(chunk=16, exec_steps=8, hold_timeout_steps=50), 12)
    h.run(200)
    st = h.executor.stats
    done = [r for r in st.records if r.outcome == "executed"][:-1]
    assert done and all(r.first_step == 12 and r.executed == 4 for r in done)  # 16 - 12 steps were still ahead
    assert st.held_ticks > 0 and st.safe_holds == 0


def test_bad_chunks_are_dropped_whole_and_the_plan_in_force_continues():
    bad = {3, 4}

    def chunks(seq, obs_tick):
        c = ramp_chunk(obs_tick, 16)
        if seq == 3:
            c[5, 2] = np.nan
        if seq == 4:
            c[:, 3] = 9.0  # a knee far outside its range: a broken policy
        return c

    h = Harness(ExecutorConfig(chunk=16, exec_steps=8, engage_steps=0), 2, chunks)
    h.run(120)
    st = h.executor.stats
    reasons = {r.seq: r.reason for r in st.records if r.outcome == "invalid"}
    assert set(reasons) == bad
    assert "NaN" in reasons[3] and "left_knee_joint.pos" in reasons[4]
    q = h.joint()
    assert np.isfinite(q).all() and np.all(np.array([w[0].joint_pos[3] for w in h.windows]) < 2.9)
    assert st.executed_chunks >= 10


def test_no_chunks_for_a_while_ramps_to_the_safe_standing_pose():
    config = ExecutorConfig(chunk=16, exec_steps=8, hold_timeout_steps=10, safe_ramp_steps=20)
    h = Harness(config, 1, lambda seq, t: ramp_chunk(t, 16, offset=0.4))
    h.run(80)
    assert h.executor.mode == TRACKING
    h.latency = 10_000  # the policy stops answering
    h.run(100, start=80)
    assert h.executor.mode == SAFE and h.executor.stats.safe_holds == 1
    q = h.joint()
    assert q[-1] == pytest.approx(DEFAULT_JOINT_POS[RAMP_JOINT], abs=1e-9)
    start = int(np.flatnonzero(np.diff(q[80:]) < 0)[0]) + 80  # the ramp down starts here
    assert np.abs(np.diff(q[start:])).max() < (q[start] - q[-1]) * 1.5 / 21 + 1e-9


def test_the_window_holds_the_plan_end_still():
    h = Harness(ExecutorConfig(chunk=16, exec_steps=8), 2, horizon=30)
    h.run(40)
    window = h.windows[-1]
    assert len(window) == 31
    tail = window[-1]
    assert np.all(tail.joint_vel == 0) and np.all(tail.root_lin_vel == 0)
    assert np.diff([f.time for f in window]) == pytest.approx(np.full(30, 0.02))


def test_holding_mode_is_reported_when_the_plan_runs_out():
    h = Harness(ExecutorConfig(chunk=16, exec_steps=8, hold_timeout_steps=100), 1)
    h.run(30)
    h.latency = 10_000
    h.run(30, start=30)
    assert h.executor.mode == HOLDING and h.executor.stats.held_ticks > 0
