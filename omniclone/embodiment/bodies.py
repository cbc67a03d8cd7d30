"""Named body sets of the G1: every link in model order, tracked bodies, end-effectors, anchor."""

from __future__ import annotations

import numpy as np

# The 30 links of the G1 in MJCF order (mjlab's robot body order, and that of mjlab/BeyondMimic npz files).
BODY_NAMES: tuple[str, ...] = (
    "pelvis",
    "left_hip_pitch_link",
    "left_hip_roll_link",
    "left_hip_yaw_link",
    "left_knee_link",
    "left_ankle_pitch_link",
    "left_ankle_roll_link",
    "right_hip_pitch_link",
    "right_hip_roll_link",
    "right_hip_yaw_link",
    "right_knee_link",
    "right_ankle_pitch_link",
    "right_ankle_roll_link",
    "waist_yaw_link",
    "waist_roll_link",
    "torso_link",
    "left_shoulder_pitch_link",
    "left_shoulder_roll_link",
    "left_shoulder_yaw_link",
    "left_elbow_link",
    "left_wrist_roll_link",
    "left_wrist_pitch_link",
    "left_wrist_yaw_link",
    "right_shoulder_pitch_link",
    "right_shoulder_roll_link",
    "right_shoulder_yaw_link",
    "right_elbow_link",
    "right_wrist_roll_link",
    "right_wrist_pitch_link",
    "right_wrist_yaw_link",
)
NUM_BODIES: int = len(BODY_NAMES)
BODY_INDEX: dict[str, int] = {name: i for i, name in enumerate(BODY_NAMES)}

ROOT_BODY: str = "pelvis"
ANCHOR_BODY: str = "torso_link"

# The 14 links BeyondMimic tracks: rewards and MPJPE are computed over these.
TRACKED_BODIES: tuple[str, ...] = (
    "pelvis",
    "left_hip_roll_link",
    "left_knee_link",
    "left_ankle_roll_link",
    "right_hip_roll_link",
    "right_knee_link",
    "right_ankle_roll_link",
    "torso_link",
    "left_shoulder_roll_link",
    "left_elbow_link",
    "left_wrist_yaw_link",
    "right_shoulder_roll_link",
    "right_elbow_link",
    "right_wrist_yaw_link",
)
HANDS: tuple[str, ...] = ("left_wrist_yaw_link", "right_wrist_yaw_link")
FEET: tuple[str, ...] = ("left_ankle_roll_link", "right_ankle_roll_link")
END_EFFECTORS: tuple[str, ...] = HANDS + FEET

# Foot contact geoms of the MJCF (seven spheres-capsules per foot), and the sole sites.
FOOT_GEOM_PATTERN: str = r"^(left|right)_foot[1-7]_collision$"
FOOT_SITES: tuple[str, ...] = ("left_foot", "right_foot")
PELVIS_IMU_SITE: str = "imu_in_pelvis"


def body_indices(names: tuple[str, ...] | list[str]) -> np.ndarray:
    """Indices into BODY_NAMES of the named links, with a clear error for unknown names."""
    unknown = [n for n in names if n not in BODY_INDEX]
    if unknown:
        raise KeyError(f"unknown G1 bodies {unknown}; expected names from omniclone.embodiment.BODY_NAMES")
    return np.array([BODY_INDEX[n] for n in names], dtype=np.int64)


TRACKED_BODY_INDICES: np.ndarray = body_indices(TRACKED_BODIES)
END_EFFECTOR_INDICES: np.ndarray = body_indices(END_EFFECTORS)
HAND_INDICES: np.ndarray = body_indices(HANDS)
FOOT_INDICES: np.ndarray = body_indices(FEET)
ANCHOR_INDEX: int = BODY_INDEX[ANCHOR_BODY]
for _arr in (TRACKED_BODY_INDICES, END_EFFECTOR_INDICES, HAND_INDICES, FOOT_INDICES):
    _arr.setflags(write=False)
