"""Walking and running gaits as `MotionTargets`: footprints fixed in stance, swing arcs, pelvis bounce and sway.

A stride is two steps; each foot is in stance for `duty` of a stride (walking > 0.5: double support;
running < 0.5: flight phases with a ballistic pelvis). The pelvis moves at `speed` along a path that
turns at `turn_rate`; each stance foot sits still where the hip passes over it at mid-stance.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from omniclone import rotations as rot
from omniclone.bench.motiongen.curves import min_jerk
from omniclone.bench.motiongen.footgeom import foot_geometry
from omniclone.bench.motiongen.stance import rolled_sole, toe_pivot
from omniclone.bench.motiongen.targets import MotionTargets, heading_quat
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, JOINT_INDEX

GRAVITY = 9.81
SWING_ORIENTATION_WEIGHT = 0.05  # a swinging foot keeps its heading but may pitch within the ankle's range


@dataclass(frozen=True)
class GaitParams:
    speed: float  # m/s along the heading
    cadence: float  # steps per second
    duty: float  # stance fraction of a stride, per foot
    step_width: float = 0.24  # m between the two sole centres
    pelvis_height: float = 0.74  # mean pelvis height (m)
    bounce: float = 0.012  # walking: vertical pelvis amplitude (m); running adds its flight arc
    sway: float = 0.02  # lateral pelvis amplitude (m)
    clearance: float = 0.07  # swing apex of the sole (m)
    turn_rate: float = 0.0  # rad/s
    lean: float = 0.05  # forward torso pitch (rad)
    pelvis_pitch: float = 0.03  # forward pelvis pitch (rad)
    pelvis_yaw: float = 0.05  # pelvis rotation amplitude with the stride (rad)
    foot_offset: float = 0.0  # m: where the sole sits ahead of the hip at mid-stance
    arm_swing: float = 0.3  # shoulder pitch amplitude (rad)
    elbow: float = 0.6  # elbow flexion (rad)
    phase: float = 0.0  # stride phase at t = 0, in [0, 1)
    heel_off: float = 0.3  # rad the heel lifts about the toe by the end of stance
    lift_lead: float = 0.12  # fraction of the swing spent lifting (and setting down) before moving horizontally
    swing_peak_skew: float = 1.0  # < 1 puts the swing apex earlier (a running heel kick behind the body)
    lateral_speed: float = 0.0  # m/s sideways (positive = left), for side-stepping variety


def _path(p: GaitParams, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pelvis path (T, 2) and heading (T,) for constant speed and turn rate."""
    yaw = p.turn_rate * t
    if abs(p.turn_rate) < 1e-9:
        xy = np.stack([p.speed * t, p.lateral_speed * t], axis=1)
    else:
        w = p.turn_rate
        x = (p.speed * np.sin(w * t) + p.lateral_speed * (np.cos(w * t) - 1.0)) / w
        y = (p.speed * (1.0 - np.cos(w * t)) + p.lateral_speed * np.sin(w * t)) / w
        xy = np.stack([x, y], axis=1)
    return xy, yaw


def _vertical(p: GaitParams, t: np.ndarray, stride: float) -> np.ndarray:
    """Pelvis height: a small double-frequency bounce walking; spring-mass dips and ballistic flights running."""
    step = stride / 2.0
    stance = p.duty * stride
    # time since the latest touchdown of either foot (left touches down at phase 0, right at 0.5)
    tau = np.mod(t / stride + p.phase, 0.5) * stride
    if p.duty >= 0.5:
        mid = 0.5 * stance  # highest at mid single-support, i.e. half a step after touchdown of the other
        return p.pelvis_height + p.bounce * np.cos(2 * np.pi * (tau - mid + 0.5 * step) / step)
    flight = step - stance
    vz = 0.5 * GRAVITY * flight
    dip = vz * stance / np.pi
    z = np.where(
        tau < stance,
        -dip * np.sin(np.pi * tau / stance),
        vz * (tau - stance) - 0.5 * GRAVITY * (tau - stance) ** 2,
    )
    mean_offset = (-2 * dip * stance / np.pi + vz * flight**2 / 2 - GRAVITY * flight**3 / 6) / step
    return p.pelvis_height + z - mean_offset


HEEL_OFF_FRACTION = 0.4  # last part of stance in which the heel rolls up about the toe


LEG_REACH_FRACTION = 0.95  # of the straight leg (hip pitch joint to sole site): keeps the knee off its singularity


@lru_cache(maxsize=1)
def _leg_geometry() -> tuple[np.ndarray, float]:
    """Hip pitch joints in the pelvis frame (2, 3) and the straight-leg length to the sole site (m)."""
    from omniclone.embodiment.kinematics import g1_kinematics
    from omniclone.embodiment.bodies import body_indices

    kin = g1_kinematics()
    zeros = np.zeros(29)
    pos, _ = kin.fk(np.zeros(3), np.array([1.0, 0, 0, 0]), zeros)
    hips = pos[body_indices(("left_hip_pitch_link", "right_hip_pitch_link"))]
    ankle = pos[body_indices(("left_ankle_roll_link",))][0]
    site = ankle + foot_geometry().site_pos[0]  # zero pose: link frames aligned with the world
    return hips, float(np.linalg.norm(hips[0] - site))


def _overreach(root_pos: np.ndarray, root_quat: np.ndarray, foot_pos: np.ndarray) -> float:
    """How far (m) the pelvis must come down so that no sole target lies beyond the legs' reach."""
    hips_local, length = _leg_geometry()
    reach = LEG_REACH_FRACTION * length
    worst = -np.inf
    for side in (0, 1):
        hip = root_pos + rot.quat_apply(root_quat, np.broadcast_to(hips_local[side], root_pos.shape))
        d_xy = np.linalg.norm(foot_pos[:, side, :2] - hip[:, :2], axis=1)
        allowed = np.sqrt(np.maximum(reach**2 - d_xy**2, 0.0))
        worst = max(worst, float(np.max(hip[:, 2] - foot_pos[:, side, 2] - allowed)))
    return worst


def gait_targets(p: GaitParams, duration: float, fps: float, name: str = "") -> MotionTargets:
    """Targets for `duration` seconds of steady gait."""
    T = int(round(duration * fps)) + 1
    t = np.arange(T) / fps
    stride = 2.0 / p.cadence
    stance = p.duty * stride
    if not 0.2 <= p.duty <= 0.8:
        raise ValueError(f"gait duty factor {p.duty} outside [0.2, 0.8]")
    xy, yaw = _path(p, t)
    sole_lift = -foot_geometry().sole_below_site  # site height when the lowest sole point touches the floor

    def path_at(times: np.ndarray):
        return _path(p, times)

    foot_pos = np.zeros((T, 2, 3))
    foot_quat = np.zeros((T, 2, 4))
    foot_ori_weight = np.ones((T, 2))
    toe = toe_pivot()  # sole-site frame: the toe point the heel-off rolls about
    heel_time = HEEL_OFF_FRACTION * stance
    for side, (sign, offset) in enumerate(((+1.0, 0.0), (-1.0, 0.5))):
        first = np.floor(p.phase - offset) - 2
        ks = np.arange(first, first + duration / stride + 5)
        lands = (ks - p.phase + offset) * stride
        mids = lands + 0.5 * stance
        mxy, myaw = path_at(mids)
        left = np.stack([-np.sin(myaw), np.cos(myaw)], axis=1)
        fwd = np.stack([np.cos(myaw), np.sin(myaw)], axis=1)
        prints = mxy + sign * 0.5 * p.step_width * left + p.foot_offset * fwd
        k = np.searchsorted(lands, t, side="right") - 1
        since = t - lands[k]
        in_stance = since < stance
        # stance: flat on the print, the heel rolling up about the toe in the last part
        roll_in = (since - (stance - heel_time)) / heel_time if heel_time > 0 else np.full_like(t, -1.0)
        stance_pitch = np.where(roll_in > 0, p.heel_off * min_jerk(roll_in), 0.0)
        stance_pos, stance_quat = rolled_sole(prints[k], myaw[k], stance_pitch, toe, sole_lift)
        # swing: lift, travel to the next print (minimum jerk), set down; the toe-off pitch unwinds by mid-swing
        s = np.clip((since - stance) / (stride - stance), 0.0, 1.0)
        b = min_jerk((s - p.lift_lead) / (1.0 - 2.0 * p.lift_lead))[:, None]
        start, _ = rolled_sole(prints[k], myaw[k], np.full_like(t, p.heel_off), toe, sole_lift)
        end = np.column_stack([prints[k + 1], np.full_like(t, sole_lift)])
        swing_pos = (1 - b) * start + b * end
        swing_pos[:, 2] += p.clearance * np.sin(np.pi * s**p.swing_peak_skew) ** 2
        swing_yaw = (1 - b[:, 0]) * myaw[k] + b[:, 0] * myaw[k + 1]
        swing_quat = heading_quat(swing_yaw, p.heel_off * (1.0 - min_jerk(2.0 * s)))
        foot_pos[:, side] = np.where(in_stance[:, None], stance_pos, swing_pos)
        foot_quat[:, side] = np.where(in_stance[:, None], stance_quat, swing_quat)
        foot_ori_weight[:, side] = np.where(in_stance, 1.0, SWING_ORIENTATION_WEIGHT)
    phase = 2 * np.pi * (t / stride + p.phase)  # 0 = left touchdown
    lateral = p.sway * np.cos(phase - np.pi * p.duty)  # towards the left foot during its stance
    left_dir = np.stack([-np.sin(yaw), np.cos(yaw)], axis=1)
    root_xy = xy + lateral[:, None] * left_dir
    root_z = _vertical(p, t, stride)
    root_z -= max(0.0, _overreach(np.column_stack([root_xy, root_z]), heading_quat(yaw + p.pelvis_yaw * np.cos(phase), p.pelvis_pitch), foot_pos))
    # the pelvis turns its swing-side hip forward: yaw peaks at each touchdown
    pelvis_yaw = yaw + p.pelvis_yaw * np.cos(phase)
    root_quat = heading_quat(pelvis_yaw, p.pelvis_pitch)
    torso_quat = heading_quat(yaw, p.lean)
    posture = np.tile(DEFAULT_JOINT_POS, (T, 1))
    # arms swing against the legs: the left arm is furthest back when the left foot touches down
    for side, shift in (("left", 0.0), ("right", np.pi)):
        posture[:, JOINT_INDEX[f"{side}_shoulder_pitch_joint"]] = DEFAULT_JOINT_POS[JOINT_INDEX[f"{side}_shoulder_pitch_joint"]] + p.arm_swing * np.cos(phase + shift)
        posture[:, JOINT_INDEX[f"{side}_elbow_joint"]] = p.elbow
    return MotionTargets(
        fps=fps,
        root_pos=np.column_stack([root_xy, root_z]),
        root_quat=root_quat,
        foot_pos=foot_pos,
        foot_quat=foot_quat,
        foot_ori_weight=foot_ori_weight,
        torso_quat=torso_quat,
        posture=posture,
        name=name,
    )
