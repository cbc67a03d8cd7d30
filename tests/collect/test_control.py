"""Target limits, the command buffer's hold/engage logic, and camera interpolation (no robot needed)."""

import threading
import time

import numpy as np
import pytest

from omniclone import rotations as rot
from omniclone.collect.command_buffer import CommandBuffer, HoldPolicy
from omniclone.runtime.camera import CameraFrame, FrameTimeline
from omniclone.collect.layout import default_command
from omniclone.runtime.safety import TargetLimits, Targets
from omniclone.runtime.synthetic_camera import decode_time, fit_blend, synthetic_frame
from omniclone.embodiment import DEFAULT_JOINT_POS, EFFORT_LIMIT, KP, RobotState, joint_limits
from omniclone.embodiment import head as H


def _state(t=0.0, yaw=0.0):
    return RobotState(time=t, joint_pos=DEFAULT_JOINT_POS.copy(), joint_vel=np.zeros(29), root_pos=np.array([0, 0, 0.78]),
                      root_quat=rot.yaw_to_quat(np.array(yaw)), root_lin_vel=np.zeros(3), root_ang_vel=np.zeros(3),
                      imu_quat=rot.yaw_to_quat(np.array(yaw)), imu_gyro=np.zeros(3))


def test_limits_clamp_range_and_torque():
    lim = TargetLimits(clamp_torque=True)
    jl = joint_limits()
    q = DEFAULT_JOINT_POS.copy()
    wanted = q.copy()
    wanted[3] = jl.upper[3] + 1.0  # beyond the knee range
    wanted[0] = q[0] - 10 * EFFORT_LIMIT[0] / KP[0]  # within range? clamp to range first, then torque
    out, report = lim.apply(Targets(wanted, np.array([2.0, -3.0]), np.full(12, 1.5)), q)
    assert out.joints[3] <= jl.upper[3] + 1e-12
    assert np.all(np.abs(KP * (out.joints - q)) <= EFFORT_LIMIT + 1e-9)  # PD torque at standstill never exceeds the motor
    np.testing.assert_allclose(out.head, [H.HEAD_UPPER[0], H.HEAD_LOWER[1]])
    assert np.all(out.hands == 1.0)
    assert report.joint_range >= 1 and report.torque >= 1 and report.head == 2 and report.hands == 12


def test_torque_is_left_to_the_motors_by_default():
    """By default only ranges are clamped: a target far from the joint (a large PD torque) passes, the motor saturates it."""
    lim = TargetLimits()
    q = DEFAULT_JOINT_POS.copy()
    wanted = lim.upper.copy()  # every joint at the top of its range
    assert np.count_nonzero(np.abs(KP * (wanted - q)) > EFFORT_LIMIT) >= 10  # asking far more torque than the motors have
    out, report = lim.apply(Targets(wanted, np.zeros(2), np.full(12, 0.5)), q, np.zeros(29))
    np.testing.assert_array_equal(out.joints, wanted)
    assert report.torque == 0 and report.joint_range == 0


def test_torque_window_accounts_for_the_pd_damping_term():
    """With joint velocities the clamp binds where kp (q* - q) - kd qdot would exceed the limit, and nowhere else."""
    from omniclone.controller.tracker import default_tracker
    from omniclone.embodiment.actuation import actuation_of

    act = actuation_of(default_tracker())
    lim = TargetLimits(actuation=act, clamp_torque=True)
    rng = np.random.default_rng(3)
    q = DEFAULT_JOINT_POS.copy()
    for _ in range(200):
        qd = rng.uniform(-8.0, 8.0, 29)
        wanted = q + rng.uniform(-2.5, 2.5, 29) * act.torque_limit / act.kp
        wanted = np.clip(wanted, lim.lower, lim.upper)
        out, report = lim.apply(Targets(wanted, np.zeros(2), np.full(12, 0.5)), q, qd)
        pd = act.kp * (out.joints - q) - act.kd * qd
        assert np.all(np.abs(pd) <= act.torque_limit + 1e-9)  # the motor is never asked for more than its limit
        within = np.abs(act.kp * (wanted - q) - act.kd * qd) <= act.torque_limit
        np.testing.assert_array_equal(out.joints[within], wanted[within])  # a torque the motor delivers is never taken away
        assert report.torque == int(np.count_nonzero(~within))


def test_torque_limits_follow_the_controllers_actuation_model():
    from dataclasses import replace

    from omniclone.embodiment.actuation import MJLAB_ACTUATION

    stiff = replace(MJLAB_ACTUATION, name="stiff", kp=2.5 * MJLAB_ACTUATION.kp)  # same torque limits, stiffer PD
    q = DEFAULT_JOINT_POS.copy()
    wanted = q + 0.9 * MJLAB_ACTUATION.torque_limit / MJLAB_ACTUATION.kp  # reachable with the soft gains only
    wanted = np.clip(wanted, joint_limits().lower, joint_limits().upper)
    soft, _ = TargetLimits(clamp_torque=True).apply(Targets(wanted, np.zeros(2), np.full(12, 0.5)), q)
    hard, report = TargetLimits(actuation=stiff, clamp_torque=True).apply(Targets(wanted, np.zeros(2), np.full(12, 0.5)), q)
    np.testing.assert_allclose(soft.joints, wanted)
    assert report.torque > 20
    assert np.all(np.abs(stiff.kp * (hard.joints - q)) <= stiff.torque_limit + 1e-9)  # that model's PD torque stays in its limit


def test_command_buffer_engages_holds_and_resumes():
    policy = HoldPolicy(timeout_s=0.25, hold_blend_s=1.0, engage_blend_s=0.5)
    buf = CommandBuffer(policy)
    state = _state(yaw=0.4)
    # before any command: the safe pose at the robot's heading
    c0 = buf.command_at(0.0, state)
    np.testing.assert_allclose(c0.joint_pos, DEFAULT_JOINT_POS)
    assert rot.quat_yaw(c0.waist_quat) == pytest.approx(0.4)
    target = default_command(0.4)
    target.joint_pos = DEFAULT_JOINT_POS + 0.3
    buf.push(target, 1.0)
    np.testing.assert_allclose(buf.command_at(1.0, state).joint_pos, DEFAULT_JOINT_POS)  # the engage blend starts here
    assert buf.mode == "track"
    half = buf.command_at(1.25, state)  # halfway through the 0.5 s engage blend
    np.testing.assert_allclose(half.joint_pos, DEFAULT_JOINT_POS + 0.15, atol=1e-12)
    buf.push(target, 1.5)
    np.testing.assert_allclose(buf.command_at(1.5, state).joint_pos, DEFAULT_JOINT_POS + 0.3, atol=1e-12)
    # commands stop: after the timeout the reference blends back to the default pose over 1 s
    assert buf.command_at(1.7, state).joint_pos[0] == pytest.approx(DEFAULT_JOINT_POS[0] + 0.3)
    held = buf.command_at(1.76, state)  # 0.26 s after the last command: the hold starts
    assert buf.mode == "hold" and buf.holds == 1
    np.testing.assert_allclose(held.joint_pos, DEFAULT_JOINT_POS + 0.3, atol=1e-12)
    np.testing.assert_allclose(buf.command_at(2.26, state).joint_pos, DEFAULT_JOINT_POS + 0.15, atol=1e-9)
    np.testing.assert_allclose(buf.command_at(2.80, state).joint_pos, DEFAULT_JOINT_POS, atol=1e-12)


def test_reference_velocities_are_finite_differences():
    buf = CommandBuffer(HoldPolicy(timeout_s=10, hold_blend_s=0, engage_blend_s=0))
    state = _state()
    dt = 0.02
    for k in range(40):
        c = default_command(0.5 * k * dt)  # turning at 0.5 rad/s
        c.joint_pos = DEFAULT_JOINT_POS + 0.1 * k * dt  # every joint at 0.1 rad/s
        buf.push(c, k * dt)
        _, ref = buf.reference_at(k * dt, dt, state)
    np.testing.assert_allclose(ref.joint_vel, 0.1, rtol=1e-6)
    np.testing.assert_allclose(ref.root_ang_vel, [0, 0, 0.5], atol=1e-6)
    np.testing.assert_allclose(ref.root_pos, state.root_pos)


def test_interpolated_images_are_exact_blends_on_the_50hz_grid():
    """30 Hz synthetic frames, 50 Hz ticks: each tick's image decodes back to the tick's instant."""
    timeline = FrameTimeline(capacity=64)
    capture = np.arange(40) / 30.0
    for n, t in enumerate(capture):
        timeline.push(CameraFrame(float(t), synthetic_frame(n, 40, 4)))
    ticks = np.arange(60) * 0.02
    decoded = []
    for t in ticks:
        image = timeline.image_at(float(t), timeout=0.0)
        decoded.append((t, decode_time(image, np.arange(len(capture)), capture, near=float(t) + 0.01)))
    assert all(got is not None for _, got in decoded)
    err = np.array([abs(a - b) for a, b in decoded])
    assert err.max() < 0.0005  # uint8 rounding of the blend weight: < 0.5 ms
    # the weights really are blends, not the nearest frame
    w, residual = fit_blend(timeline.image_at(0.02, timeout=0.0), 0)
    assert w == pytest.approx(0.6, abs=0.005) and residual < 1.0


def test_image_at_waits_for_the_frame_after_t():
    timeline = FrameTimeline()
    timeline.push(CameraFrame(0.0, synthetic_frame(0, 40, 4)))
    assert timeline.image_at(0.01, timeout=0.0) is None  # the frame after 10 ms does not exist yet
    threading.Timer(0.1, lambda: timeline.push(CameraFrame(1 / 30, synthetic_frame(1, 40, 4)))).start()
    start = time.perf_counter()
    image = timeline.image_at(0.02, timeout=2.0)
    assert 0.05 < time.perf_counter() - start < 1.5
    assert decode_time(image, np.array([0, 1]), np.array([0.0, 1 / 30]), near=0.02) == pytest.approx(0.02, abs=5e-4)
    timeline.push(CameraFrame(0.01, synthetic_frame(2, 40, 4)))  # older than the last: dropped, counted
    assert timeline.out_of_order == 1
