"""Foot targets through touch-down and lift-off: continuous, rolling on the toe, no heading catch-up jumps.

The human is the G1's own standing pose read as key points (no data files needed); its right foot
rolls onto the toe (heel-off), lifts and swings, turning on the way.
"""

import numpy as np
import pytest

from omniclone.embodiment import BODY_INDEX
from omniclone.embodiment.kinematics import g1_kinematics
from omniclone.retarget.calibration import calibrate
from omniclone.retarget.feet import sole_geometry
from omniclone.retarget.skeleton import G1_TARGET_OF_KEYPOINT, KEYPOINTS, KP
from omniclone.retarget.targets import FootConfig, TargetBuilder

DT = 0.02
TOE_AHEAD = 0.13  # m, the human toe key point ahead of the ankle


def standing_keypoints() -> np.ndarray:
    """Key points (K, 3) of the G1 standing straight on the floor, toes ahead of the ankles, neck and head above."""
    pos, _ = g1_kinematics().fk(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(29))
    k = np.full((len(KEYPOINTS), 3), np.nan)
    for kp, link in G1_TARGET_OF_KEYPOINT.items():
        if link is not None:
            k[KP[kp]] = pos[BODY_INDEX[link]]
    for s in ("left", "right"):
        k[KP[f"{s}_toe"]] = k[KP[f"{s}_ankle"]] + np.array([TOE_AHEAD, 0.0, -0.03])
    k[:, 2] -= k[KP["left_toe"], 2]  # toes on the floor
    mid_shoulder = 0.5 * (k[KP["left_shoulder"]] + k[KP["right_shoulder"]])
    k[KP["neck"]] = mid_shoulder + np.array([0.0, 0.0, 0.08])
    k[KP["head"]] = mid_shoulder + np.array([0.0, 0.0, 0.2])
    return k


def _pitch_about(v: np.ndarray, angle: float) -> np.ndarray:
    """v turned about the world y axis by `angle` (positive: a point ahead goes down)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]])


def heel_off_lift_and_turn(k0: np.ndarray) -> list[np.ndarray]:
    """Right foot: 0.3 s still, heel-off about the toe to 40 deg in 0.3 s, toe lifts 10 cm and the foot turns
    45 deg in 0.3 s, then it levels out in the air in 0.3 s and stays there."""
    ankle0, toe0 = k0[KP["right_ankle"]], k0[KP["right_toe"]]
    frames = []
    for i in range(int(1.5 / DT)):
        t = i * DT
        k = k0.copy()
        roll = np.radians(40.0) * (np.clip((t - 0.3) / 0.3, 0.0, 1.0) - np.clip((t - 0.9) / 0.3, 0.0, 1.0))
        lift = 0.10 * np.clip((t - 0.6) / 0.3, 0.0, 1.0)
        turn = np.radians(45.0) * np.clip((t - 0.6) / 0.3, 0.0, 1.0)
        c, s = np.cos(turn), np.sin(turn)
        yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        toe = toe0 + np.array([0.0, 0.0, lift])
        k[KP["right_toe"]] = toe
        k[KP["right_ankle"]] = toe + yaw @ _pitch_about(ankle0 - toe0, roll)
        k[KP["right_knee"]] = k0[KP["right_knee"]] + (k[KP["right_ankle"]] - ankle0)
        frames.append(k)
    return frames


def _yaw_pitch_of(R: np.ndarray) -> tuple[float, float]:
    return float(np.arctan2(R[1, 0], R[0, 0])), float(-np.arcsin(np.clip(R[2, 0], -1.0, 1.0)))


def _run(frames, cfg=FootConfig()):
    builder = TargetBuilder(calibrate(frames[0]), feet=cfg)
    out = []
    for i, k in enumerate(frames):
        t = builder.build(k, None if i == 0 else DT)
        out.append((t.contact[1], t.positions["right_ankle_roll_link"].copy(), t.orientations["right_ankle_roll_link"].copy()))
    return out


def test_planted_foot_rolls_on_its_toe_and_lifts_off_without_a_jump():
    frames = heel_off_lift_and_turn(standing_keypoints())
    cfg = FootConfig()
    out = _run(frames, cfg)
    contact = np.array([c for c, _, _ in out])
    pitch = np.array([_yaw_pitch_of(R)[1] for _, _, R in out])
    yaw = np.unwrap([_yaw_pitch_of(R)[0] for _, _, R in out])
    # the foot stays planted while it rolls on the toe, and is released when the toe lifts
    assert np.all(contact[: int(0.6 / DT) + 1] == 1.0) and np.all(contact[int(0.8 / DT):] == 0.0)
    # planted, the robot foot rolls with the human's beyond the flat band: 40 deg less the band
    assert pitch[int(0.6 / DT)] == pytest.approx(np.radians(40.0) - cfg.flat_pitch, abs=1e-6)
    # ... about its toe: the sole's front sphere does not move while the contact weight is 1, and touches the floor
    sole = sole_geometry()
    front = int(np.argmax(sole.centres[:, 0]))
    spheres = np.array([ankle + sole.centres @ R.T for _, ankle, R in out[: int(0.6 / DT)]])
    assert np.abs(spheres[:, front, :2] - spheres[0, front, :2]).max() < 1e-3
    assert np.abs(spheres[:, :, 2].min(axis=1) - sole.radius).max() < 1e-9
    # lift-off: the pitch never moves faster than the human's own roll plus the released band over the ramp
    human_rate = np.radians(40.0) / 0.3
    assert np.abs(np.diff(pitch)).max() <= DT * human_rate + cfg.flat_pitch * DT / cfg.contact_ramp_time + 1e-9
    # the turn made while planted is held, then caught up no faster than catch_up_rate on top of the human's turn
    turn_rate = np.radians(45.0) / 0.3
    assert np.abs(np.diff(yaw)).max() <= DT * (turn_rate + cfg.catch_up_rate) + 1e-9
    assert abs(yaw[-1] - np.radians(45.0)) < np.radians(3.0)  # and the foot ends up turned with the human's


def test_the_old_lift_off_switch_is_gone():
    """The same heel-off with the flat band as wide as the roll (the foot kept flat while planted, as before)
    releases all of the roll within the contact ramp: much faster than the human moved."""
    frames = heel_off_lift_and_turn(standing_keypoints())
    flat = _run(frames, FootConfig(flat_pitch=np.radians(40.0)))
    rolling = _run(frames)
    rate = lambda out: np.abs(np.diff([_yaw_pitch_of(R)[1] for _, _, R in out])).max() / DT  # noqa: E731
    assert rate(flat) > 2.0 * rate(rolling)


def test_scaling_matrix_rebuilds_a_complete_frame_as_the_segment_tree_does():
    """scale_keypoints' one-product path (a complete frame) equals the segment-by-segment path; a frame with a key
    point missing takes that path, and the missing key point's subtree stays NaN."""
    from omniclone.retarget.calibration import scale_keypoints, scaling_matrix

    k = standing_keypoints()
    cal = calibrate(k)
    rng = np.random.default_rng(3)
    moved = k + rng.normal(0.0, 0.1, k.shape)
    anchor = np.array([0.3, -0.2, 0.7])
    tree = scale_keypoints(moved, cal, anchor)
    product = scale_keypoints(moved, cal, anchor, scaling_matrix(cal))
    assert list(product) == list(tree)
    assert max(float(np.abs(product[n] - tree[n]).max()) for n in tree) < 1e-12
    assert np.allclose(tree["mid_hip"], anchor)  # the anchor is where the mid-hip goes
    missing = moved.copy()
    missing[KP["left_elbow"]] = np.nan
    held = scale_keypoints(missing, cal, anchor, scaling_matrix(cal))
    assert np.isnan(held["left_wrist"]).all() and np.isnan(held["left_elbow"]).all()
    assert np.allclose(held["right_wrist"], tree["right_wrist"])
