"""Fast, varied motions on the LAFAN1 rig (joint names, y up, centimetres, 30 fps), built from joint angles.

LAFAN1 itself (Ubisoft La Forge, CC BY-NC-ND) may not be shipped; these clips exercise the same loader
path (skeleton detection, unit and up-axis detection) with the motions that break retargeters: fast
overhead arm raises, fast spins in place, kicks, a crouch and rise, stepping in place with the hands at
chest height, and a fight-like mix. Every clip starts standing (the calibration frame). Each motion is
written as world angles of the body segments (thigh and shank angles from the vertical, arm elevation),
turned into BVH joint rotations, so the feet stay where the motion says (flat on the floor, or lifted).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from omniclone.retarget.bvh import Bvh, BvhJoint
from omniclone.retarget.human import HumanMotion, human_motion_from_bvh

FPS = 30.0
# (name, parent, offset in cm: x to the actor's left, y up, z forward), a LAFAN1-sized adult (legs 43.5 + 42.4 cm)
_RIG = (
    ("Hips", None, (0.0, 0.0, 0.0)),
    ("LeftUpLeg", "Hips", (10.5, -2.0, 0.0)),
    ("LeftLeg", "LeftUpLeg", (0.0, -43.5, 0.0)),
    ("LeftFoot", "LeftLeg", (0.0, -42.4, 0.0)),
    ("LeftToe", "LeftFoot", (0.0, -7.0, 15.0)),
    ("RightUpLeg", "Hips", (-10.5, -2.0, 0.0)),
    ("RightLeg", "RightUpLeg", (0.0, -43.5, 0.0)),
    ("RightFoot", "RightLeg", (0.0, -42.4, 0.0)),
    ("RightToe", "RightFoot", (0.0, -7.0, 15.0)),
    ("Spine", "Hips", (0.0, 7.0, 0.0)),
    ("Spine1", "Spine", (0.0, 12.0, 0.0)),
    ("Spine2", "Spine1", (0.0, 12.0, 0.0)),
    ("Neck", "Spine2", (0.0, 22.0, 0.0)),
    ("Head", "Neck", (0.0, 10.0, 0.0)),
    ("LeftShoulder", "Spine2", (3.0, 18.0, 0.0)),
    ("LeftArm", "LeftShoulder", (14.0, 0.0, 0.0)),
    ("LeftForeArm", "LeftArm", (28.0, 0.0, 0.0)),
    ("LeftHand", "LeftForeArm", (25.0, 0.0, 0.0)),
    ("RightShoulder", "Spine2", (-3.0, 18.0, 0.0)),
    ("RightArm", "RightShoulder", (-14.0, 0.0, 0.0)),
    ("RightForeArm", "RightArm", (-28.0, 0.0, 0.0)),
    ("RightHand", "RightForeArm", (-25.0, 0.0, 0.0)),
)
_NAMES = [j[0] for j in _RIG]
_ROT = ("Zrotation", "Yrotation", "Xrotation")  # LAFAN1's order
THIGH, SHANK, ANKLE_HEIGHT, HIP_DROP = 43.5, 42.4, 8.0, 2.0
STANDING_HIPS = ANKLE_HEIGHT + THIGH + SHANK + HIP_DROP  # cm, the Hips joint of the actor standing straight


def _rx(a):
    return Rotation.from_euler("x", a).as_matrix()


def _ry(a):
    return Rotation.from_euler("y", a).as_matrix()


def _rz(a):
    return Rotation.from_euler("z", a).as_matrix()


def ramp(t: np.ndarray, start: float, duration: float) -> np.ndarray:
    """0 before `start`, 1 after `start + duration`, a minimum-jerk rise in between (peak rate 1.875 / duration)."""
    s = np.clip((t - start) / duration, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


def pulse(t: np.ndarray, start: float, rise: float, hold: float, fall: float) -> np.ndarray:
    """0 -> 1 over `rise` s from `start`, held `hold` s, back to 0 over `fall` s."""
    return ramp(t, start, rise) - ramp(t, start + rise + hold, fall)


class Pose:
    """Per-frame body angles (rad) of one clip; all zero is standing straight, arms down, facing +z."""

    def __init__(self, n: int):
        z = lambda: np.zeros(n)  # noqa: E731
        self.n = n
        self.yaw, self.lean = z(), z()  # whole body about the vertical; trunk and pelvis forward
        # per side (0 left, 1 right): thigh forward of the vertical, knee flexion, arm elevation (0 down, pi overhead),
        # arm swing forward, elbow flexion
        self.thigh, self.knee = np.zeros((2, n)), np.zeros((2, n))
        self.arm, self.arm_forward, self.elbow = np.full((2, n), 0.15), np.zeros((2, n)), np.full((2, n), 0.2)
        self.offset = np.zeros((n, 3))  # cm added to the Hips (x left, y up, z forward in the unrotated frame)


def to_bvh(pose: Pose, name: str) -> Bvh:
    """The pose as an in-memory LAFAN1-rig BVH. Standing feet keep their soles on the floor: the hips are lowered
    by what the lower (stance) leg's thigh and shank angles take off its length."""
    n = pose.n
    local = {j: np.broadcast_to(np.eye(3), (n, 3, 3)).copy() for j in _NAMES}
    root_pos = np.zeros((n, 3))
    shank_world = pose.knee - pose.thigh  # shank angle behind the vertical
    leg_height = THIGH * np.cos(pose.thigh) + SHANK * np.cos(shank_world)  # (2, n) hip joint above the ankle
    stance = np.argmax(leg_height, axis=0)  # the longer (lower-reaching) leg stands
    for i in range(n):
        R_root = _ry(pose.yaw[i]) @ _rx(pose.lean[i])
        local["Hips"][i] = R_root
        for s, side in enumerate(("Left", "Right")):
            a, b = pose.thigh[s, i], shank_world[s, i]
            local[f"{side}UpLeg"][i] = _rx(-a - pose.lean[i])
            local[f"{side}Leg"][i] = _rx(a + b)
            local[f"{side}Foot"][i] = _rx(-b)  # sole flat
            sign = 1.0 if s == 0 else -1.0
            local[f"{side}Arm"][i] = _ry(-sign * pose.arm_forward[s, i]) @ _rz(sign * (pose.arm[s, i] - np.pi / 2))
            local[f"{side}ForeArm"][i] = _ry(-sign * pose.elbow[s, i])
        k = stance[i]
        a, b, lean = pose.thigh[k, i], shank_world[k, i], pose.lean[i]
        # in the heading frame: the stance ankle stays under the hips' rest position, its sole on the floor
        hip_joint = np.array([0.0, -HIP_DROP * np.cos(lean), -HIP_DROP * np.sin(lean)])
        forward = THIGH * np.sin(a) - SHANK * np.sin(b)
        root_pos[i] = _ry(pose.yaw[i]) @ np.array([0.0, ANKLE_HEIGHT + leg_height[k, i] - hip_joint[1], -forward - hip_joint[2]])
    root_pos += pose.offset
    joints, motion, column = [], [], 0
    for j, (jname, parent, offset) in enumerate(_RIG):
        channels = (("Xposition", "Yposition", "Zposition") if parent is None else ()) + _ROT
        joints.append(BvhJoint(jname, -1 if parent is None else _NAMES.index(parent), np.array(offset, dtype=np.float64), channels, column))
        column += len(channels)
        if parent is None:
            motion.append(root_pos)
        motion.append(Rotation.from_matrix(local[jname]).as_euler("ZYX", degrees=True))
    return Bvh(f"synthetic:{name}", tuple(joints), 1.0 / FPS, np.concatenate(motion, axis=1), n)


def _time(seconds: float) -> np.ndarray:
    return np.arange(int(seconds * FPS) + 1) / FPS


def arm_raises() -> Pose:
    """Standing still, both arms thrown overhead and back down, fast (about 12 rad/s at the shoulder), 7 times;
    the last four alternate left and right."""
    t = _time(8.0)
    p = Pose(len(t))
    for k in range(7):
        start = 0.5 + k * 1.0
        for s in (0, 1):
            lag = 0.4 if (k >= 3 and s == 1) else 0.0
            p.arm[s] += 2.8 * pulse(t, start + lag, 0.35, 0.15, 0.35)
            p.elbow[s] += 0.6 * pulse(t, start + lag, 0.2, 0.3, 0.35)
    return p


def spins() -> Pose:
    """Two fast full turns in place (peak 9.8 rad/s), arms half out, a pause between them."""
    t = _time(5.0)
    p = Pose(len(t))
    p.yaw = 2 * np.pi * (ramp(t, 0.5, 1.2) + ramp(t, 2.5, 1.2))
    p.arm += 1.1 * ramp(t, 0.2, 0.3)
    p.knee += 0.25 * (pulse(t, 0.4, 0.2, 1.3, 0.3) + pulse(t, 2.4, 0.2, 1.3, 0.3))
    p.thigh += 0.12 * (pulse(t, 0.4, 0.2, 1.3, 0.3) + pulse(t, 2.4, 0.2, 1.3, 0.3))
    return p


def kicks() -> Pose:
    """Front kicks, right then left, twice each: the thigh to 1.6 rad in 0.25 s, knee flexed then snapped straight."""
    t = _time(7.0)
    p = Pose(len(t))
    p.arm += 0.45
    p.elbow += 1.6  # guard
    for k in range(4):
        s = 1 - k % 2
        start = 0.6 + 1.5 * k
        p.thigh[s] += 1.6 * pulse(t, start, 0.25, 0.1, 0.35)
        p.knee[s] += 1.2 * pulse(t, start, 0.12, 0.0, 0.13) + 1.0 * pulse(t, start + 0.35, 0.15, 0.0, 0.25)
        p.arm[1 - s] += 0.6 * pulse(t, start, 0.25, 0.1, 0.35)
    return p


def crouch_and_rise() -> Pose:
    """Down into a deep squat (hips from 0.96 m to about 0.45 m) in 0.6 s, held, up in 0.5 s; three times,
    arms swinging forward for balance."""
    t = _time(7.0)
    p = Pose(len(t))
    for k in range(3):
        s = pulse(t, 0.5 + 2.1 * k, 0.6, 0.5, 0.5)
        p.thigh += 1.45 * s
        p.knee += 2.15 * s
        p.lean += 0.55 * s
        p.arm += 1.2 * s
        p.arm_forward += 1.3 * s
    return p


def march() -> Pose:
    """Stepping in place, mostly slow (a step every 0.6 s, thigh to 0.7 rad), hands held at chest height."""
    t = _time(8.0)
    p = Pose(len(t))
    p.arm += 0.35
    p.arm_forward += 0.9
    p.elbow += 1.9
    for k in range(12):
        s = k % 2
        start = 0.5 + 0.6 * k
        p.thigh[s] += 0.7 * pulse(t, start, 0.2, 0.05, 0.25)
        p.knee[s] += 1.3 * pulse(t, start, 0.2, 0.05, 0.25)
    return p


def fight() -> Pose:
    """Boxing-like mix: bouncing on the knees, fast punches (elbow snapping straight at up to 16 rad/s),
    uppercuts raising an arm overhead, a turn of the trunk with each punch."""
    t = _time(8.0)
    p = Pose(len(t))
    p.arm += 0.5
    p.arm_forward += 0.8
    p.elbow += 1.8
    bounce = 0.5 - 0.5 * np.cos(2 * np.pi * 2.0 * t)
    p.thigh += 0.25 * bounce
    p.knee += 0.5 * bounce
    for k in range(12):
        s = k % 2
        start = 0.4 + 0.6 * k
        if k % 3 == 2:  # an uppercut that ends overhead
            p.arm[s] += 2.3 * pulse(t, start, 0.2, 0.1, 0.3)
            p.elbow[s] -= 1.2 * pulse(t, start, 0.2, 0.1, 0.3)
        else:
            p.elbow[s] -= 1.7 * pulse(t, start, 0.12, 0.05, 0.2)
            p.arm_forward[s] += 0.6 * pulse(t, start, 0.12, 0.05, 0.2)
            p.arm[s] += 0.8 * pulse(t, start, 0.12, 0.05, 0.2)
        p.yaw += (0.35 if s else -0.35) * pulse(t, start, 0.12, 0.05, 0.2)
    return p


CASES = {"arm_raises": arm_raises, "spins": spins, "kicks": kicks, "crouch_and_rise": crouch_and_rise, "march": march, "fight": fight}


def synthetic_bvh(name: str) -> Bvh:
    return to_bvh(CASES[name](), name)


def synthetic_motion(name: str) -> HumanMotion:
    """One of `CASES` as the loader reads it: metres, z up, LAFAN1 skeleton detected from the joint names."""
    return human_motion_from_bvh(synthetic_bvh(name))
