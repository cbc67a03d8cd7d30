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


_LERPED_FIELDS: tuple[str, ...] = ("root_pos", "joint_pos", "joint_vel", "root_lin_vel", "root_ang_vel", "head_pos", "hand_pos")


def blend_window(a: list[ReferenceFrame], b: list[ReferenceFrame], alpha: float,
                 kinematics: FrameKinematics | None = None) -> list[ReferenceFrame]:
    """Each b[k] blended from a[k] (a shorter `a` repeats its last frame) `alpha` of the way: positions linear, the
    root orientation by slerp, body poses by FK. One vectorised pass over the window: a ramp re-blends the whole look-ahead every tick, inside the
    loop's latency budget. A field missing on one side takes the other's; hands of another size take b's."""
    if alpha >= 1.0:
        return list(b)
    src = [a[min(k, len(a) - 1)] for k in range(len(b))]
    if alpha <= 0.0:
        return src
    fields: dict[str, list] = {}
    for name in _LERPED_FIELDS:
        xs, ys = [getattr(f, name) for f in src], [getattr(f, name) for f in b]
        stacked = _stacked_pair(xs, ys)
        if stacked is not None:
            fields[name] = list((1.0 - alpha) * stacked[0] + alpha * stacked[1])
        elif name == "hand_pos":
            fields[name] = [(1.0 - alpha) * x + alpha * y if x is not None and y is not None and np.shape(x) == np.shape(y) else y
                            for x, y in zip(xs, ys)]
        else:
            fields[name] = [y if x is None else x if y is None else (1.0 - alpha) * x + alpha * y for x, y in zip(xs, ys)]
    quats = rot.quat_slerp(np.asarray([f.root_quat for f in src], dtype=np.float64), np.asarray([f.root_quat for f in b], dtype=np.float64), alpha)
    out = []
    for k, (x, y) in enumerate(zip(src, b)):
        frame = ReferenceFrame(time=y.time, root_quat=quats[k], **{name: fields[name][k] for name in _LERPED_FIELDS})
        if kinematics is not None and (x.body_pos is not None or y.body_pos is not None):
            kinematics.fill_bodies(frame)
        out.append(frame)
    return out


def _stacked_pair(xs: list, ys: list) -> tuple[np.ndarray, np.ndarray] | None:
    """Both lists as (n, ...) float arrays when every entry is present and all have one shape, else None."""
    if any(x is None for x in xs) or any(y is None for y in ys):
        return None
    try:
        x, y = np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64)
    except ValueError:  # entries of different shapes
        return None
    return (x, y) if x.shape == y.shape else None


def pose_frame(state: RobotState, time: float, kinematics: FrameKinematics | None = None) -> ReferenceFrame:
    """The robot's own pose now (root, joints, head), at rest: where a ramp starts when the robot was put somewhere new."""
    z3 = np.zeros(3)
    frame = ReferenceFrame(
        time=time,
        root_pos=np.asarray(state.root_pos, dtype=np.float64).copy(),
        root_quat=np.asarray(state.root_quat, dtype=np.float64).copy(),
        joint_pos=np.asarray(state.joint_pos, dtype=np.float64).copy(),
        joint_vel=np.zeros(len(JOINT_NAMES)),
        root_lin_vel=z3,
        root_ang_vel=z3.copy(),
        head_pos=None if state.head_pos is None else np.asarray(state.head_pos, dtype=np.float64).copy(),
    )
    return kinematics.fill_bodies(frame) if kinematics is not None else frame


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
