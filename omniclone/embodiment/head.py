"""The G1-Comp 2-DoF actuated head carrying a RealSense D455, kept out of the tracker's 29 joints."""

from __future__ import annotations

import math

import numpy as np

HEAD_JOINT_NAMES: tuple[str, ...] = ("head_yaw_joint", "head_pitch_joint")
# Yaw +-50 deg; pitch -90 deg (looking straight down) to +22.7 deg (looking up).
HEAD_LOWER: np.ndarray = np.array([math.radians(-50.0), math.radians(-90.0)])
HEAD_UPPER: np.ndarray = np.array([math.radians(50.0), math.radians(22.7)])
HEAD_DEFAULT: np.ndarray = np.array([0.0, math.radians(-30.0)])  # looking down at a table in front
# Small position servos: stiff enough to settle in ~0.1 s, light enough to be negligible for balance.
HEAD_KP: float = 8.0
HEAD_KD: float = 0.4
HEAD_EFFORT_LIMIT: float = 4.0
HEAD_ARMATURE: float = 0.005
HEAD_LINK_MASS: tuple[float, float] = (0.08, 0.12)  # yaw link; pitch link with the D455 (72 g) and bracket

HEAD_CAMERA_NAME: str = "head_camera"
HEAD_CAMERA_HEIGHT: int = 480
HEAD_CAMERA_WIDTH: int = 640
HEAD_CAMERA_FOVY_DEG: float = 65.0  # D455 colour sensor, vertical field of view
TRACKING_CAMERA_NAME: str = "tracking"  # the MJCF's own chase camera

for _arr in (HEAD_LOWER, HEAD_UPPER, HEAD_DEFAULT):
    _arr.setflags(write=False)
