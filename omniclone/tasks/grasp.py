"""How the scripted operator holds the cube: the right hand's side grasp, and where the wrists rest in the default pose."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from omniclone.embodiment.bodies import HAND_INDICES
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS
from omniclone.embodiment.hand_model import RIGHT_PALM_NORMAL, grasp_point
from omniclone.tasks.plan import STAND_PELVIS_Z, HandGrasp

# The wrist-yaw link nearly level: fingers forward and tipped up FINGER_PITCH_UP (their tips clear the table top
# by a finger's width when the tracker lets the hand sag a few degrees), the right palm facing left (+y), thumb up.
# The hand comes from the cube's right side; the fingers close around its far side.
FINGER_PITCH_UP: float = -0.08  # rad
SIDE_GRASP_QUAT: tuple[float, float, float, float] = (float(np.cos(-FINGER_PITCH_UP / 2)), 0.0, float(np.sin(-FINGER_PITCH_UP / 2)), 0.0)


def right_hand_grasp(edge: float) -> HandGrasp:
    """The right hand's side grasp of a cube of edge `edge` (m)."""
    return HandGrasp(tuple(float(v) for v in grasp_point("right", edge)), SIDE_GRASP_QUAT, tuple(float(v) for v in RIGHT_PALM_NORMAL))


@lru_cache(maxsize=1)
def home_wrists() -> tuple[np.ndarray, np.ndarray]:
    """Both wrist-yaw links' world positions (2, 3) and orientations (2, 4) in the default pose at the planning pelvis height."""
    from omniclone.embodiment.frame_kinematics import FrameKinematics

    pos, quat = FrameKinematics().body_poses(np.array([0.0, 0.0, STAND_PELVIS_Z]), np.array([1.0, 0, 0, 0]), DEFAULT_JOINT_POS)
    pos, quat = pos[HAND_INDICES], quat[HAND_INDICES]
    pos.setflags(write=False)
    quat.setflags(write=False)
    return pos, quat
