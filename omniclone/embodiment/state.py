"""`RobotState`: what the robot reports at one instant, the same for simulation and hardware."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from omniclone.embodiment.g1 import NUM_JOINTS


@dataclass
class RobotState:
    """One instant of the G1.

    Frames: positions, orientations (w x y z) and linear velocities are in the world frame;
    `root_ang_vel` is the pelvis angular velocity in the world frame and `imu_gyro` the same
    rotation rate measured by the pelvis IMU in its own (body) frame. Body arrays follow
    `BODY_NAMES`; they are privileged (exact in simulation, estimated or absent on hardware).
    """

    time: float
    joint_pos: np.ndarray  # (29,)
    joint_vel: np.ndarray  # (29,)
    root_pos: np.ndarray  # (3,) pelvis
    root_quat: np.ndarray  # (4,) pelvis, wxyz
    root_lin_vel: np.ndarray  # (3,) world
    root_ang_vel: np.ndarray  # (3,) world
    imu_quat: np.ndarray  # (4,) pelvis IMU orientation, wxyz
    imu_gyro: np.ndarray  # (3,) pelvis IMU angular velocity, IMU frame
    imu_acc: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) IMU frame, m/s^2
    joint_torque: np.ndarray = field(default_factory=lambda: np.zeros(NUM_JOINTS))  # (29,) applied
    body_pos: np.ndarray | None = None  # (30, 3)
    body_quat: np.ndarray | None = None  # (30, 4)
    body_lin_vel: np.ndarray | None = None  # (30, 3)
    body_ang_vel: np.ndarray | None = None  # (30, 3)
    head_pos: np.ndarray | None = None  # (2,) head yaw, pitch

    def __post_init__(self) -> None:
        for name, size in (("joint_pos", NUM_JOINTS), ("joint_vel", NUM_JOINTS), ("root_quat", 4), ("root_pos", 3)):
            value = getattr(self, name)
            if np.shape(value) != (size,):
                raise ValueError(f"RobotState.{name}: expected shape ({size},), got {np.shape(value)}")
