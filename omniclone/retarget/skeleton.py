"""Human skeletons: canonical key points, the G1 link each drives, and joint-name maps for common rigs.

Every human input (BVH, joint arrays, a live body tracker) is reduced to the same canonical key
points, so scaling and IK never see a rig's own names. A `HumanSkeleton` says which of its joints
is which key point; `detect_skeleton` picks the map whose names a file uses.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

# Canonical key points, in this order everywhere (arrays (..., K, 3)).
KEYPOINTS: tuple[str, ...] = (
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
    "left_toe",
    "right_toe",
    "neck",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
)
KP: dict[str, int] = {name: i for i, name in enumerate(KEYPOINTS)}
NUM_KEYPOINTS: int = len(KEYPOINTS)
# Without these the body cannot be retargeted; the toes and head only refine foot and head direction.
REQUIRED_KEYPOINTS: tuple[str, ...] = tuple(k for k in KEYPOINTS if k not in ("left_toe", "right_toe", "head"))

# The G1 link whose origin a key point's scaled position drives (None: used for directions only).
G1_TARGET_OF_KEYPOINT: dict[str, str | None] = {
    "left_hip": "left_hip_roll_link",
    "right_hip": "right_hip_roll_link",
    "left_knee": "left_knee_link",
    "right_knee": "right_knee_link",
    "left_ankle": "left_ankle_roll_link",
    "right_ankle": "right_ankle_roll_link",
    "left_toe": None,
    "right_toe": None,
    "neck": None,
    "head": None,
    "left_shoulder": "left_shoulder_roll_link",
    "right_shoulder": "right_shoulder_roll_link",
    "left_elbow": "left_elbow_link",
    "right_elbow": "right_elbow_link",
    "left_wrist": "left_wrist_yaw_link",
    "right_wrist": "right_wrist_yaw_link",
}


@dataclass(frozen=True)
class HumanSkeleton:
    """A rig's joint names for each canonical key point (`joint_of`), plus names that identify the rig."""

    name: str
    joint_of: dict[str, str]  # canonical key point -> the rig's joint name (prefixes such as "mixamorig:" stripped)
    signature: tuple[str, ...] = ()  # joints that tell this rig from similar ones

    def keypoint_indices(self, joint_names: tuple[str, ...] | list[str]) -> np.ndarray:
        """Index into `joint_names` of each canonical key point, -1 where the rig lacks it."""
        stripped = [strip_prefix(n) for n in joint_names]
        where = {n: i for i, n in enumerate(stripped)}
        idx = np.full(NUM_KEYPOINTS, -1, dtype=np.int64)
        for k, kp in enumerate(KEYPOINTS):
            joint = self.joint_of.get(kp)
            if joint is not None and joint in where:
                idx[k] = where[joint]
        return idx

    def missing(self, joint_names: tuple[str, ...] | list[str]) -> list[str]:
        """Required key points this rig's names do not provide in `joint_names`."""
        idx = self.keypoint_indices(joint_names)
        return [kp for kp in REQUIRED_KEYPOINTS if idx[KP[kp]] < 0]


def strip_prefix(name: str) -> str:
    """A joint name without namespace prefixes ("mixamorig:LeftArm", "Rig|LeftArm" -> "LeftArm")."""
    return re.split(r"[:|]", name)[-1]


def _sided(left: dict[str, str]) -> dict[str, str]:
    """A map given for the left side (and the midline), completed with the "Right..." joints."""
    both = dict(left)
    for kp, joint in left.items():
        if kp.startswith("left_"):
            both["right_" + kp.removeprefix("left_")] = joint.replace("Left", "Right", 1)
    return both


_MIXAMO_LIKE = {
    "left_hip": "LeftUpLeg",
    "left_knee": "LeftLeg",
    "left_ankle": "LeftFoot",
    "left_shoulder": "LeftArm",
    "left_elbow": "LeftForeArm",
    "left_wrist": "LeftHand",
    "neck": "Neck",
    "head": "Head",
}

CMU = HumanSkeleton(
    "cmu",
    _sided({**_MIXAMO_LIKE, "left_toe": "LeftToeBase", "neck": "Neck"}),
    signature=("LHipJoint", "RHipJoint", "LowerBack", "Neck1", "LeftFingerBase", "LThumb"),
)
LAFAN1 = HumanSkeleton(
    "lafan1",
    _sided({**_MIXAMO_LIKE, "left_toe": "LeftToe"}),
    signature=("LeftToe", "RightToe", "Spine2"),
)
MIXAMO = HumanSkeleton(
    "mixamo",
    _sided({**_MIXAMO_LIKE, "left_toe": "LeftToeBase"}),
    signature=("Spine2", "LeftToeBase", "HeadTop_End", "LeftToe_End", "LeftHandIndex1"),
)
# Biovision / Motion Analysis style (assimp's Boxing_Toes.bvh): LeftCollar, LeftShoulder = upper arm, LeftHip, LeftKnee.
BIOVISION = HumanSkeleton(
    "biovision",
    _sided(
        {
            "left_hip": "LeftHip",
            "left_knee": "LeftKnee",
            "left_ankle": "LeftAnkle",
            "left_toe": "LeftToes",
            "left_shoulder": "LeftShoulder",
            "left_elbow": "LeftElbow",
            "left_wrist": "LeftWrist",
            "neck": "Neck",
            "head": "Head",
        }
    ),
    signature=("LeftCollar", "RightCollar", "LeftHip", "LeftKnee", "LeftAnkle", "Chest"),
)
# Joint-position arrays that already use the canonical names (what `omniclone.retarget.body_stream` carries).
CANONICAL = HumanSkeleton("canonical", {kp: kp for kp in KEYPOINTS}, signature=("left_hip", "right_wrist"))

SKELETONS: dict[str, HumanSkeleton] = {s.name: s for s in (CMU, LAFAN1, MIXAMO, BIOVISION, CANONICAL)}


def get_skeleton(name_or_skeleton: str | HumanSkeleton, joint_names: tuple[str, ...] | list[str]) -> HumanSkeleton:
    """The named skeleton ("auto" detects it from `joint_names`), checked to provide every required key point."""
    if isinstance(name_or_skeleton, HumanSkeleton):
        skeleton = name_or_skeleton
    elif name_or_skeleton == "auto":
        return detect_skeleton(joint_names)
    elif name_or_skeleton in SKELETONS:
        skeleton = SKELETONS[name_or_skeleton]
    else:
        raise ValueError(f"unknown skeleton {name_or_skeleton!r}; expected auto or one of {sorted(SKELETONS)}")
    missing = skeleton.missing(joint_names)
    if missing:
        raise ValueError(f"skeleton {skeleton.name!r} needs joints for {missing}; the rig's joints are {list(joint_names)}")
    return skeleton


def detect_skeleton(joint_names: tuple[str, ...] | list[str]) -> HumanSkeleton:
    """The known rig whose maps cover every required key point, preferring the most matching signature joints."""
    stripped = {strip_prefix(n) for n in joint_names}
    prefixed = any(strip_prefix(n) != n for n in joint_names)
    best, best_score = None, -1.0
    for skeleton in SKELETONS.values():
        if skeleton.missing(joint_names):
            continue
        score = sum(n in stripped for n in skeleton.signature) + 0.5 * (skeleton is MIXAMO and prefixed)
        score += 0.01 * sum(j in stripped for j in skeleton.joint_of.values())
        if score > best_score:
            best, best_score = skeleton, score
    if best is None:
        tried = {s.name: s.missing(joint_names) for s in SKELETONS.values()}
        raise ValueError(f"no known skeleton fits joints {sorted(stripped)}; missing key points per skeleton: {tried}")
    return best
