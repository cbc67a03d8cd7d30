"""The Unitree G1 29-DoF as data: joint order, motors, armature, PD gains, default pose, limits.

Every other module reads these facts from here. Joint limits come from the robot
description itself (mjlab's G1 MJCF); motor data are Unitree's rotor inertias and
gear ratios, from which the armature-based gains of mjlab follow:
kp = armature * (2 pi 10 Hz)^2, kd = 2 * zeta * armature * (2 pi 10 Hz), zeta = 2.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from omniclone.embodiment.assets import g1_mjcf_path

# Unitree SDK / MJCF order: left leg 6, right leg 6, waist yaw/roll/pitch, left arm 7, right arm 7.
JOINT_NAMES: tuple[str, ...] = (
    "left_hip_pitch_joint",
    "left_hip_roll_joint",
    "left_hip_yaw_joint",
    "left_knee_joint",
    "left_ankle_pitch_joint",
    "left_ankle_roll_joint",
    "right_hip_pitch_joint",
    "right_hip_roll_joint",
    "right_hip_yaw_joint",
    "right_knee_joint",
    "right_ankle_pitch_joint",
    "right_ankle_roll_joint",
    "waist_yaw_joint",
    "waist_roll_joint",
    "waist_pitch_joint",
    "left_shoulder_pitch_joint",
    "left_shoulder_roll_joint",
    "left_shoulder_yaw_joint",
    "left_elbow_joint",
    "left_wrist_roll_joint",
    "left_wrist_pitch_joint",
    "left_wrist_yaw_joint",
    "right_shoulder_pitch_joint",
    "right_shoulder_roll_joint",
    "right_shoulder_yaw_joint",
    "right_elbow_joint",
    "right_wrist_roll_joint",
    "right_wrist_pitch_joint",
    "right_wrist_yaw_joint",
)
NUM_JOINTS: int = len(JOINT_NAMES)
JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINT_NAMES)}

ROOT_JOINT_NAME = "floating_base_joint"


@dataclass(frozen=True)
class Motor:
    """One Unitree joint motor: rotor inertias and gear ratios of its two-stage planetary gearbox."""

    name: str
    rotor_inertia: tuple[float, float, float]
    gear_ratio: tuple[float, float, float]
    effort_limit: float  # N m
    velocity_limit: float  # rad/s

    @property
    def armature(self) -> float:
        """Reflected inertia at the output shaft (kg m^2)."""
        i1, i2, i3 = self.rotor_inertia
        _, g2, g3 = self.gear_ratio
        return i1 * (g2 * g3) ** 2 + i2 * g3**2 + i3


MOTOR_5020 = Motor("5020", (0.139e-4, 0.017e-4, 0.169e-4), (1.0, 1.0 + 46 / 18, 1.0 + 56 / 16), 25.0, 37.0)
MOTOR_7520_14 = Motor("7520-14", (0.489e-4, 0.098e-4, 0.533e-4), (1.0, 4.5, 1.0 + 48 / 22), 88.0, 32.0)
MOTOR_7520_22 = Motor("7520-22", (0.489e-4, 0.109e-4, 0.738e-4), (1.0, 4.5, 5.0), 139.0, 20.0)
MOTOR_4010 = Motor("4010", (0.068e-4, 0.0, 0.0), (1.0, 5.0, 5.0), 5.0, 22.0)

# (pattern, motor, number of motors driving the joint). Waist pitch/roll and the ankles are
# four-bar linkages driven by two 5020 motors; at the nominal 1:1 ratio their armature and
# effort add up (the assumption mjlab makes).
_JOINT_MOTOR_RULES: tuple[tuple[str, Motor, int], ...] = (
    (r".*_(elbow|shoulder_pitch|shoulder_roll|shoulder_yaw|wrist_roll)_joint", MOTOR_5020, 1),
    (r".*_(hip_pitch|hip_yaw)_joint|waist_yaw_joint", MOTOR_7520_14, 1),
    (r".*_(hip_roll|knee)_joint", MOTOR_7520_22, 1),
    (r".*_(wrist_pitch|wrist_yaw)_joint", MOTOR_4010, 1),
    (r"waist_(pitch|roll)_joint|.*_ankle_(pitch|roll)_joint", MOTOR_5020, 2),
)

PD_NATURAL_FREQUENCY_HZ: float = 10.0
PD_DAMPING_RATIO: float = 2.0
SOFT_JOINT_LIMIT_FACTOR: float = 0.9  # mjlab's soft_joint_pos_limit_factor
ACTION_SCALE_EFFORT_FRACTION: float = 0.25  # mjlab: action scale = 0.25 * effort / kp


def _motor_of(joint: str) -> tuple[Motor, int]:
    for pattern, motor, count in _JOINT_MOTOR_RULES:
        if re.fullmatch(pattern, joint):
            return motor, count
    raise KeyError(f"no motor rule for joint {joint!r}")


def _per_joint(value_of) -> np.ndarray:
    arr = np.array([value_of(*_motor_of(j)) for j in JOINT_NAMES], dtype=np.float64)
    arr.setflags(write=False)
    return arr


_OMEGA = 2.0 * math.pi * PD_NATURAL_FREQUENCY_HZ

ARMATURE: np.ndarray = _per_joint(lambda m, n: n * m.armature)
EFFORT_LIMIT: np.ndarray = _per_joint(lambda m, n: n * m.effort_limit)
VELOCITY_LIMIT: np.ndarray = _per_joint(lambda m, n: m.velocity_limit)
KP: np.ndarray = _per_joint(lambda m, n: n * m.armature * _OMEGA**2)
KD: np.ndarray = _per_joint(lambda m, n: 2.0 * PD_DAMPING_RATIO * n * m.armature * _OMEGA)
ACTION_SCALE: np.ndarray = (ACTION_SCALE_EFFORT_FRACTION * EFFORT_LIMIT / KP).copy()
ACTION_SCALE.setflags(write=False)

# The knees-bent stance mjlab's tracking task uses as its default (and holosoma's policy too).
DEFAULT_ROOT_HEIGHT: float = 0.76
_DEFAULT_POSE = {
    "hip_pitch": -0.312,
    "knee": 0.669,
    "ankle_pitch": -0.363,
    "elbow": 0.6,
    "left_shoulder_roll": 0.2,
    "right_shoulder_roll": -0.2,
    "shoulder_pitch": 0.2,
}


def _default_joint_pos() -> np.ndarray:
    q = np.zeros(NUM_JOINTS)
    for i, name in enumerate(JOINT_NAMES):
        stem = name.removesuffix("_joint")
        side_free = stem.removeprefix("left_").removeprefix("right_")
        q[i] = _DEFAULT_POSE.get(stem, _DEFAULT_POSE.get(side_free, 0.0))
    q.setflags(write=False)
    return q


DEFAULT_JOINT_POS: np.ndarray = _default_joint_pos()


@dataclass(frozen=True)
class JointLimits:
    """Position limits (rad) per joint in SDK order, from the MJCF."""

    lower: np.ndarray
    upper: np.ndarray

    def soft(self, factor: float = SOFT_JOINT_LIMIT_FACTOR) -> "JointLimits":
        """Limits shrunk about their midpoint by `factor` (mjlab's soft limits)."""
        mid = 0.5 * (self.lower + self.upper)
        half = 0.5 * (self.upper - self.lower) * factor
        return JointLimits(mid - half, mid + half)

    def violations(self, q: np.ndarray, tol: float = 1e-6) -> np.ndarray:
        """Boolean mask (…, 29) of values outside the limits by more than tol."""
        return (q < self.lower - tol) | (q > self.upper + tol)

    def clamp(self, q: np.ndarray) -> np.ndarray:
        return np.clip(q, self.lower, self.upper)


@lru_cache(maxsize=1)
def joint_limits() -> JointLimits:
    """Joint position limits read from mjlab's G1 MJCF (the one description of the robot)."""
    root = ET.parse(g1_mjcf_path()).getroot()
    ranges: dict[str, tuple[float, float]] = {}
    for joint in root.iter("joint"):
        rng = joint.get("range")
        if rng is not None:
            lo, hi = (float(v) for v in rng.split())
            ranges[joint.get("name", "")] = (lo, hi)
    missing = [j for j in JOINT_NAMES if j not in ranges]
    if missing:
        raise ValueError(f"{g1_mjcf_path()}: joints without a range attribute: {missing}")
    lower = np.array([ranges[j][0] for j in JOINT_NAMES])
    upper = np.array([ranges[j][1] for j in JOINT_NAMES])
    lower.setflags(write=False)
    upper.setflags(write=False)
    return JointLimits(lower, upper)


def joint_indices(names: tuple[str, ...] | list[str]) -> np.ndarray:
    """SDK-order indices of the named joints, with a clear error for unknown names."""
    unknown = [n for n in names if n not in JOINT_INDEX]
    if unknown:
        raise KeyError(f"unknown G1 joints {unknown}; expected names from omniclone.embodiment.JOINT_NAMES")
    return np.array([JOINT_INDEX[n] for n in names], dtype=np.int64)
