"""Operations on single reference frames the 50 Hz paths share (teleop serve, omniclone_g1, the VLA executor): body poses by FK, velocity estimates, blends, a standing pose."""

from __future__ import annotations

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment import head as H
from omniclone.embodiment.frame_kinematics import FrameKinematics
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT, JOINT_NAMES
from omniclone.embodiment.state import RobotState
from omniclone.motion.frame import ReferenceFrame

MAX_VELOCITY_GAP_S: float = 0.2  # beyond this between two frames, velocities are not estimated (zeros)


def estimate_velocities(frame: ReferenceFrame, previous: ReferenceFrame | None) -> ReferenceFrame:
    """Fill a frame's joint and root velocities by differencing with the previous frame of its stream (in place)."""
    if previous is None:
        return frame
    dt = frame.time - previous.time
    if not 0.0 < dt <= MAX_VELOCITY_GAP_S:
        return frame
    frame.joint_vel = (frame.joint_pos - previous.joint_pos) / dt
    frame.root_lin_vel = (frame.root_pos - previous.root_pos) / dt
    frame.root_ang_vel = rot.quat_to_axis_angle(rot.quat_mul(frame.root_quat, rot.quat_conj(previous.root_quat))) / dt
    return frame


def smoothstep(alpha: float) -> float:
    """0 -> 0, 1 -> 1 with zero slope at both ends, so a blend starts and ends without a velocity jump."""
    a = min(max(alpha, 0.0), 1.0)
    return a * a * (3.0 - 2.0 * a)


def blend(a: ReferenceFrame, b: ReferenceFrame, alpha: float, kinematics: FrameKinematics | None = None) -> ReferenceFrame:
    """The reference `alpha` of the way from a to b (positions linear, orientation slerp); body poses by FK."""
    if alpha >= 1.0:
        return b
    if alpha <= 0.0:
        return a

    def lerp(x, y):
        if x is None or y is None:
            return y if x is None else x
        return (1.0 - alpha) * x + alpha * y

    out = ReferenceFrame(
        time=b.time,
        root_pos=lerp(a.root_pos, b.root_pos),
        root_quat=rot.quat_slerp(a.root_quat, b.root_quat, alpha),
        joint_pos=lerp(a.joint_pos, b.joint_pos),
        joint_vel=lerp(a.joint_vel, b.joint_vel),
        root_lin_vel=lerp(a.root_lin_vel, b.root_lin_vel),
        root_ang_vel=lerp(a.root_ang_vel, b.root_ang_vel),
        head_pos=lerp(a.head_pos, b.head_pos),
        hand_pos=lerp(a.hand_pos, b.hand_pos) if np.shape(a.hand_pos) == np.shape(b.hand_pos) else b.hand_pos,
    )
    if kinematics is not None and (a.body_pos is not None or b.body_pos is not None):
        kinematics.fill_bodies(out)
    return out


def standing_frame(state: RobotState, time: float, kinematics: FrameKinematics | None = None) -> ReferenceFrame:
    """The default standing pose where the robot is now (its xy and heading), at rest: the safe hold's target."""
    root_pos = np.array([state.root_pos[0], state.root_pos[1], DEFAULT_ROOT_HEIGHT])
    frame = ReferenceFrame(
        time=time,
        root_pos=root_pos,
        root_quat=rot.quat_yaw_only(np.asarray(state.root_quat, dtype=np.float64)),
        joint_pos=DEFAULT_JOINT_POS.copy(),
        joint_vel=np.zeros(len(JOINT_NAMES)),
        root_lin_vel=np.zeros(3),
        root_ang_vel=np.zeros(3),
        head_pos=H.HEAD_DEFAULT.copy(),
    )
    return kinematics.fill_bodies(frame) if kinematics is not None else frame
