"""Retargeting real mocap onto the G1: valid motions, subject-agnostic scaling, streaming equals offline."""

import dataclasses
import warnings

import numpy as np
import pytest

from omniclone.embodiment import TRACKED_BODY_INDICES, joint_limits
from omniclone.embodiment.g1 import VELOCITY_LIMIT
from omniclone.motion import load_motion
from omniclone.retarget import OFFLINE_CONFIG, StreamingRetargeter, calibrate, follow_quality, load_human_motion, motion_quality, retarget
from omniclone.retarget.bvh import Bvh, read_bvh

from .operators import operator

SECONDS = 12.0  # of each clip: keeps the area's tests within budget


def _section(bvh: Bvh, seconds: float) -> Bvh:
    n = int(seconds * bvh.fps) + 1
    return Bvh(bvh.path, bvh.joints, bvh.frame_time, bvh.motion[:n], bvh.header_frames)


@pytest.fixture(scope="module")
def cmu_results(shared_data):
    out = {}
    for name in ("01_01", "01_03"):
        human = load_human_motion(shared_data / "bvh" / f"{name}.bvh")[: int(SECONDS * 120)]
        out[name] = (human, retarget(human, fps=50))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", ["01_01", "01_03"])
def test_cmu_clips_retarget_to_valid_g1_motions(cmu_results, name):
    _, result = cmu_results[name]
    clip = result.clip
    q = motion_quality(clip)
    lim = joint_limits()
    assert not lim.violations(clip.joint_pos, tol=1e-9).any()
    assert q.lowest_foot_point > -0.01  # no sole more than 1 cm below the floor
    assert q.stance_foot_speed < 0.05  # planted feet do not slide
    assert q.stance_fraction > 0.1  # and feet are on the floor (01_03 climbs onto obstacles much of the time)
    # each joint within its motor's velocity limit; the largest 30 Hz steps are the human's own (hop push-offs,
    # toe flicks: ~0.4-0.55 rad), no IK jump beyond them
    speed = np.abs(np.diff(clip.joint_pos, axis=0)) * clip.fps
    assert np.all(speed <= VELOCITY_LIMIT * (1 + 1e-9)) and q.largest_joint_step < 0.7, q
    # the pelvis height follows the scaled human's: standing at the start ~0.79 m (the G1's own), never buried
    assert 0.72 < clip.root_pos[0, 2] < 0.82 and clip.root_pos[:, 2].min() > 0.3
    f = follow_quality(result)
    assert f.pelvis_sunk < 0.06 and f.pelvis_sunk_frames == 0, f
    assert f.root_outliers <= f.human_hip_outliers + 2, f
    assert f.bound_active_fraction < 0.05, f


@pytest.mark.slow
def test_end_effectors_follow_the_scaled_human(cmu_results):
    """Stated: mean distance to the scaled human's wrists < 2.5 cm and ankles < 1.5 cm (measured ~1.1-1.5 and ~0.4-0.9 cm)."""
    for name, (_, result) in cmu_results.items():
        err = result.end_effector_error()
        for link in ("left_wrist_yaw_link", "right_wrist_yaw_link"):
            assert err[link]["mean"] < 0.025, (name, link, err[link])
        for link in ("left_ankle_roll_link", "right_ankle_roll_link"):
            assert err[link]["mean"] < 0.015, (name, link, err[link])


@pytest.mark.slow
def test_operators_of_147_and_194_cm_give_the_same_robot_motion(shared_data):
    """Same joint rotations, operators 1.47 m (short legs) and 1.94 m (long legs), standing at the same spot.

    Bound stated: tracked bodies differ by < 1 cm on average and < 2 cm at most with calibration
    (measured 0.2 cm / 0.5 cm); without calibration they differ by > 30 cm on average (measured ~70 cm).
    """
    bvh = _section(read_bvh(shared_data / "bvh" / "01_01.bvh"), 6.0)
    small, tall = operator(bvh, 1.47, leg_proportion=0.96), operator(bvh, 1.94, leg_proportion=1.04)
    assert abs(small.standing_height() - 1.47) < 0.01 and abs(tall.standing_height() - 1.94) < 0.01

    def difference(calibrate_on):
        a, b = retarget(small, calibrate_on=calibrate_on).clip, retarget(tall, calibrate_on=calibrate_on).clip
        d = np.linalg.norm(a.body_pos[:, TRACKED_BODY_INDICES] - b.body_pos[:, TRACKED_BODY_INDICES], axis=-1)
        return float(d.mean()), float(d.max())

    with_cal, without = difference(0), difference(None)
    print(f"tracked-body difference 1.47 m vs 1.94 m: calibrated mean {with_cal[0] * 100:.2f} cm max {with_cal[1] * 100:.2f} cm; "
          f"uncalibrated mean {without[0] * 100:.1f} cm max {without[1] * 100:.1f} cm")
    assert with_cal[0] < 0.01 and with_cal[1] < 0.02
    assert without[0] > 0.30


@pytest.mark.slow
def test_streaming_equals_offline(cmu_results):
    """Streaming (2 warm-started IK iterations per frame) vs offline (6): joints within 0.05 rad, bodies within 1 cm."""
    human, result = cmu_results["01_01"]
    skipped = result.clip.meta["skipped_reference_frames"]
    frames = human[skipped:].resample(50)
    live = StreamingRetargeter(frames.joint_names, calibration=result.calibration)
    q, body = [], []
    for i in range(frames.num_frames):
        ref = live.push(frames.positions[i], i / 50.0)
        q.append(ref.joint_pos)
        body.append(ref.body_pos)
    q, body = np.array(q), np.array(body)
    assert q.shape == result.clip.joint_pos.shape
    assert np.abs(q - result.clip.joint_pos).max() < 0.05
    assert np.linalg.norm(body - result.clip.body_pos, axis=-1).max() < 0.01


def test_streaming_calibrates_on_first_frame_and_survives_bad_frames(shared_data):
    human = load_human_motion(shared_data / "bvh" / "01_01.bvh")[1:200]
    live = StreamingRetargeter(human.joint_names)
    assert live.calibration is None
    first = live.push(human.positions[0], 0.0)
    assert live.calibration is not None and 1.4 < live.calibration.height < 1.9
    second = live.push(human.positions[1], 1 / 120)
    assert np.all(np.isfinite(second.joint_vel)) and second.body_pos.shape == (30, 3)
    # a repeated timestamp and a frame of NaN are dropped: the last good reference is held
    assert live.push(human.positions[2], 1 / 120) is second
    assert live.push(np.full_like(human.positions[2], np.nan), 2 / 120) is second
    assert live.stats.dropped == 2
    # a missing wrist is held from the previous frame
    partial = human.positions[3].copy()
    partial[human.joint_names.index("LeftHand")] = np.nan
    live.push(partial, 3 / 120)
    assert live.stats.held_keypoints == 1
    with pytest.raises(ValueError, match="lacks key points"):
        StreamingRetargeter(human.joint_names).push(np.full_like(human.positions[0], np.nan), 0.0)
    assert np.all(np.isfinite(first.root_pos))


def test_heading_follows_the_body_not_the_first_frame(shared_data):
    """Turn the whole performance by 180 degrees: the robot turns with it (no offset taken from a first frame)."""
    human = load_human_motion(shared_data / "bvh" / "01_01.bvh")[:600]
    turned = human.scaled(1.0)
    turned.positions[..., :2] *= -1.0  # rotation by pi about z
    a, b = retarget(human).clip, retarget(turned).clip
    from omniclone import rotations as rot

    dyaw = np.angle(np.exp(1j * (rot.quat_yaw(b.root_quat) - rot.quat_yaw(a.root_quat))))
    assert np.all(np.abs(np.abs(dyaw) - np.pi) < 0.05)
    np.testing.assert_allclose(a.joint_pos, b.joint_pos, atol=0.02)


@pytest.mark.slow
def test_retarget_command_writes_a_motion_clip(tmp_path, shared_data):
    from omniclone.cli import main
    from omniclone.retarget import KEYPOINTS

    human = load_human_motion(shared_data / "bvh" / "01_03.bvh")[1:361]
    np.savez(tmp_path / "joints.npz", positions=human.keypoints(), joint_names=np.array(KEYPOINTS), fps=np.array(human.fps))
    out = tmp_path / "clip.npz"
    assert main(["retarget", str(tmp_path / "joints.npz"), "--out", str(out), "--fps", "50"]) == 0
    clip = load_motion(out)
    assert clip.fps == 50 and clip.num_frames == 150
    assert clip.meta["skeleton"] == "canonical" and clip.meta["calibrated"]
    assert clip.meta["max_joint_speed"] is None and clip.meta["joint_speed_scale"] == 1.0
    assert main(["retarget", str(tmp_path / "joints.npz"), "--out", str(out), "--max-joint-speed", "2.5"]) == 0
    slow = load_motion(out)
    assert slow.meta["max_joint_speed"] == 2.5 and np.abs(np.diff(slow.joint_pos, axis=0)).max() * 50 <= 2.5 * (1 + 1e-9)
    assert main(["retarget", str(tmp_path / "missing.bvh"), "--out", str(out)]) == 2
    for bad in ("fast", "0", "-1"):
        with pytest.raises(SystemExit):
            main(["retarget", str(tmp_path / "joints.npz"), "--out", str(out), "--max-joint-speed", bad])


def test_boxing_bvh_retargets_with_its_extra_frame(shared_data):
    human = _boxing(shared_data)[:300]
    q = motion_quality(retarget(human).clip)
    assert q.joints_outside_limits == 0 and q.lowest_foot_point > -0.01 and q.stance_foot_speed < 0.05


def _boxing(shared_data):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_human_motion(shared_data / "bvh" / "Boxing_Toes.bvh")


@pytest.mark.slow
def test_joint_speed_bounds_hold_through_the_punches(shared_data):
    """Boxing 4.8-6.8 s: the human's elbows move up to ~0.9 rad per 30 Hz frame. The per-joint bounds (the motors'
    velocity limits) let the robot follow at the human's speed and are seldom active; a tighter bound given by
    the user (a scale of the motor limits, or one speed for every joint) is held, and costs reach."""
    human = _boxing(shared_data)
    cal = calibrate(human.keypoints()[0])
    punches = human[480:680]
    default = retarget(punches, calibration=cal)
    speed = np.abs(np.diff(default.clip.joint_pos, axis=0)) * default.clip.fps
    assert np.all(speed <= VELOCITY_LIMIT * (1 + 1e-9))
    assert np.all(default.joint_speed_bound == VELOCITY_LIMIT)
    assert speed.max() > 15.0  # the punches are followed at their speed, not held to a global 8.5 rad/s
    assert default.bound_active().mean() < 0.05
    half = retarget(punches, calibration=cal, config=dataclasses.replace(OFFLINE_CONFIG, joint_speed_scale=0.5))
    half_speed = np.abs(np.diff(half.clip.joint_pos, axis=0)) * half.clip.fps
    assert np.all(half_speed <= 0.5 * VELOCITY_LIMIT * (1 + 1e-9)) and half.bound_active().mean() > default.bound_active().mean()
    wrists = [f"{s}_wrist_yaw_link" for s in ("left", "right")]
    err_d, err_h = default.end_effector_error(), half.end_effector_error()
    for link in wrists:
        assert err_d[link]["mean"] <= err_h[link]["mean"] + 1e-3, (link, err_d[link], err_h[link])
    # a slow global bound is held as well (the configuration reaches the IK)
    slow = retarget(punches[:60], calibration=cal, config=dataclasses.replace(OFFLINE_CONFIG, max_joint_speed=3.0))
    assert np.abs(np.diff(slow.clip.joint_pos, axis=0)).max() * slow.clip.fps <= 3.0 * (1 + 1e-9)
    assert slow.bound_active().mean() > 0.3
    with pytest.raises(ValueError, match="max_joint_speed"):
        StreamingRetargeter(human.joint_names, config=dataclasses.replace(OFFLINE_CONFIG, max_joint_speed=0.0))
    with pytest.raises(ValueError, match="joint_speed_scale"):
        StreamingRetargeter(human.joint_names, config=dataclasses.replace(OFFLINE_CONFIG, joint_speed_scale=0.0))
