"""mjlab / BeyondMimic motion npz: `fps, joint_pos, joint_vel, body_pos_w, body_quat_w (wxyz),
body_lin_vel_w, body_ang_vel_w`, bodies in mjlab's G1 body order (the MJCF order), joints in SDK order.
What we write here trains in mjlab's tracking task as it is."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from omniclone.embodiment.bodies import NUM_BODIES
from omniclone.embodiment.g1 import NUM_JOINTS
from omniclone.motion.clip import MotionClip
from omniclone.motion.formats._checked import checked_clip
from omniclone.motion.validate import MotionFormatError, require_fps, require_shape

REQUIRED_KEYS = ("fps", "joint_pos", "body_pos_w", "body_quat_w")
ALL_KEYS = ("fps", "joint_pos", "joint_vel", "body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w")


def read(path: str | Path, *, on_limit: str = "report") -> MotionClip:
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in REQUIRED_KEYS if k not in data.files]
            if missing:
                raise MotionFormatError(path, "keys", f"missing {missing}", f"an mjlab motion npz with {ALL_KEYS}")
            fps = require_fps(path, data["fps"])
            joint_pos = np.asarray(data["joint_pos"], dtype=np.float64)
            body_pos = np.asarray(data["body_pos_w"], dtype=np.float64)
            body_quat = np.asarray(data["body_quat_w"], dtype=np.float64)
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as exc:
        if isinstance(exc, MotionFormatError):
            raise
        raise MotionFormatError(path, "file", f"not a readable npz archive ({exc})", "a complete .npz file") from exc
    require_shape(path, "joint_pos", joint_pos, (None, NUM_JOINTS))
    require_shape(path, "body_pos_w", body_pos, (joint_pos.shape[0], None, 3))
    require_shape(path, "body_quat_w", body_quat, (joint_pos.shape[0], body_pos.shape[1], 4))
    if body_pos.shape[1] < 1:
        raise MotionFormatError(path, "body_pos_w", "no bodies", f"{NUM_BODIES} bodies, pelvis first")
    return checked_clip(
        path,
        fps=fps,
        root_pos=body_pos[:, 0],
        root_quat_wxyz=body_quat[:, 0],
        joint_pos=joint_pos,
        fields=("body_pos_w[:, 0]", "body_quat_w[:, 0]", "joint_pos"),
        fmt="mjlab_npz",
        on_limit=on_limit,
        meta={"num_bodies_in_file": int(body_pos.shape[1])},
    )


def arrays(clip: MotionClip) -> dict[str, np.ndarray]:
    """The mjlab npz arrays of a clip (float32, as mjlab's csv_to_npz writes them)."""
    pos, quat, lin, ang = clip.body_states()
    return {
        "fps": np.array([clip.fps]),
        "joint_pos": clip.joint_pos.astype(np.float32),
        "joint_vel": clip.joint_vel.astype(np.float32),
        "body_pos_w": pos.astype(np.float32),
        "body_quat_w": quat.astype(np.float32),
        "body_lin_vel_w": lin.astype(np.float32),
        "body_ang_vel_w": ang.astype(np.float32),
    }


def write(clip: MotionClip, path: str | Path) -> None:
    np.savez(path, **arrays(clip))
