"""The Unitree G1 as data: joints, motors, gains, body sets, the MuJoCo scene, kinematics."""

from omniclone.embodiment.bodies import (
    ANCHOR_BODY,
    ANCHOR_INDEX,
    BODY_INDEX,
    BODY_NAMES,
    END_EFFECTOR_INDICES,
    END_EFFECTORS,
    FEET,
    FOOT_INDICES,
    HAND_INDICES,
    HANDS,
    NUM_BODIES,
    ROOT_BODY,
    TRACKED_BODIES,
    TRACKED_BODY_INDICES,
    body_indices,
)
from omniclone.embodiment.g1 import (
    ACTION_SCALE,
    ARMATURE,
    DEFAULT_JOINT_POS,
    DEFAULT_ROOT_HEIGHT,
    EFFORT_LIMIT,
    JOINT_INDEX,
    JOINT_NAMES,
    KD,
    KP,
    NUM_JOINTS,
    VELOCITY_LIMIT,
    JointLimits,
    joint_indices,
    joint_limits,
)
from omniclone.embodiment.state import RobotState
from omniclone.embodiment.timing import CAMERA_HZ, DECIMATION, PHYSICS_DT, POLICY_DT, POLICY_HZ, REFERENCE_HZ

__all__ = [name for name in dir() if name.isupper() or name in {"JointLimits", "RobotState", "body_indices", "joint_indices", "joint_limits"}]
