"""Human motion onto the G1: skeletons, subject-agnostic scaling, IK, streaming retargeting.

    from omniclone.retarget import load_human_motion, retarget, StreamingRetargeter
    human = load_human_motion("01_01.bvh")          # HumanMotion: fps, joint names, positions (T, J, 3) m, z up
    clip = retarget(human, fps=50).clip              # MotionClip for training, OmniBench, playback
    live = StreamingRetargeter(human.joint_names)    # calibrates on the first pushed frame
    ref = live.push(human.positions[0], 0.0)         # ReferenceFrame
"""

from omniclone.retarget.body_stream import BodyPosePacket, BodyStreamError, decode_body_pose, encode_body_pose
from omniclone.retarget.calibration import Calibration, CalibrationError, calibrate, g1_proportions
from omniclone.retarget.human import HumanFrame, HumanMotion, load_human_motion
from omniclone.retarget.quality import FollowQuality, MotionQuality, follow_quality, motion_quality
from omniclone.retarget.retargeter import (
    OFFLINE_CONFIG,
    RetargetConfig,
    RetargetInputError,
    RetargetResult,
    StreamingRetargeter,
    TaskWeights,
    retarget,
)
from omniclone.retarget.skeleton import KEYPOINTS, SKELETONS, HumanSkeleton, detect_skeleton
from omniclone.retarget.targets import FootConfig

__all__ = [
    "KEYPOINTS",
    "OFFLINE_CONFIG",
    "SKELETONS",
    "BodyPosePacket",
    "BodyStreamError",
    "Calibration",
    "CalibrationError",
    "FollowQuality",
    "FootConfig",
    "HumanFrame",
    "HumanMotion",
    "HumanSkeleton",
    "MotionQuality",
    "RetargetConfig",
    "RetargetInputError",
    "RetargetResult",
    "StreamingRetargeter",
    "TaskWeights",
    "calibrate",
    "decode_body_pose",
    "detect_skeleton",
    "encode_body_pose",
    "follow_quality",
    "g1_proportions",
    "load_human_motion",
    "motion_quality",
    "retarget",
]
