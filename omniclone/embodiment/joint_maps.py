"""Index maps between the SDK/MJCF joint order (ours) and other orders, defined once."""

from __future__ import annotations

import numpy as np

from omniclone.embodiment.g1 import JOINT_NAMES, joint_indices

# IsaacLab's breadth-first traversal of the G1 USD (the order IsaacLab-trained policies use).
ISAACLAB_JOINT_NAMES: tuple[str, ...] = (
    "left_hip_pitch_joint",
    "right_hip_pitch_joint",
    "waist_yaw_joint",
    "left_hip_roll_joint",
    "right_hip_roll_joint",
    "waist_roll_joint",
    "left_hip_yaw_joint",
    "right_hip_yaw_joint",
    "waist_pitch_joint",
    "left_knee_joint",
    "right_knee_joint",
    "left_shoulder_pitch_joint",
    "right_shoulder_pitch_joint",
    "left_ankle_pitch_joint",
    "right_ankle_pitch_joint",
    "left_shoulder_roll_joint",
    "right_shoulder_roll_joint",
    "left_ankle_roll_joint",
    "right_ankle_roll_joint",
    "left_shoulder_yaw_joint",
    "right_shoulder_yaw_joint",
    "left_elbow_joint",
    "right_elbow_joint",
    "left_wrist_roll_joint",
    "right_wrist_roll_joint",
    "left_wrist_pitch_joint",
    "right_wrist_pitch_joint",
    "left_wrist_yaw_joint",
    "right_wrist_yaw_joint",
)

# q_isaaclab = q_sdk[SDK_TO_ISAACLAB];  q_sdk = q_isaaclab[ISAACLAB_TO_SDK]
SDK_TO_ISAACLAB: np.ndarray = joint_indices(ISAACLAB_JOINT_NAMES)
ISAACLAB_TO_SDK: np.ndarray = np.argsort(SDK_TO_ISAACLAB)


def reorder_map(from_names: tuple[str, ...] | list[str], to_names: tuple[str, ...] | list[str]) -> np.ndarray:
    """Indices idx such that values_to = values_from[..., idx], for any two joint orders."""
    position = {n: i for i, n in enumerate(from_names)}
    missing = [n for n in to_names if n not in position]
    if missing:
        raise KeyError(f"joints {missing} are not in the source order")
    return np.array([position[n] for n in to_names], dtype=np.int64)


# Left/right mirror of the SDK order: the partner joint of each joint, and the sign
# (roll and yaw axes flip under reflection through the sagittal x-z plane; pitch axes do not).
def _mirror_tables() -> tuple[np.ndarray, np.ndarray]:
    partner, sign = [], []
    for name in JOINT_NAMES:
        if name.startswith("left_"):
            other = "right_" + name.removeprefix("left_")
        elif name.startswith("right_"):
            other = "left_" + name.removeprefix("right_")
        else:
            other = name
        partner.append(JOINT_NAMES.index(other))
        sign.append(-1.0 if ("_roll_" in name or "_yaw_" in name) else 1.0)
    return np.array(partner, dtype=np.int64), np.array(sign)


MIRROR_JOINT_PARTNER, MIRROR_JOINT_SIGN = _mirror_tables()
for _arr in (SDK_TO_ISAACLAB, ISAACLAB_TO_SDK, MIRROR_JOINT_PARTNER, MIRROR_JOINT_SIGN):
    _arr.setflags(write=False)
