"""The one place where raw arrays read from a file become a validated MotionClip."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from omniclone.embodiment.g1 import NUM_JOINTS
from omniclone.motion.clip import MotionClip
from omniclone.motion.validate import apply_limit_policy, repair_quaternions, require_finite, require_shape


def checked_clip(
    path: Path,
    *,
    fps: float,
    root_pos: np.ndarray,
    root_quat_wxyz: np.ndarray,
    joint_pos: np.ndarray,
    fields: tuple[str, str, str],
    fmt: str,
    on_limit: str,
    name: str | None = None,
    source: str | None = None,
    meta: dict[str, Any] | None = None,
) -> MotionClip:
    """Shapes, finiteness, unit quaternions and joint limits checked, each error naming `fields` as the file calls them."""
    pos_field, quat_field, joint_field = fields
    joint_pos = np.asarray(joint_pos, dtype=np.float64)
    require_shape(path, joint_field, joint_pos, (None, NUM_JOINTS))
    T = joint_pos.shape[0]
    root_pos = np.asarray(root_pos, dtype=np.float64)
    root_quat_wxyz = np.asarray(root_quat_wxyz, dtype=np.float64)
    require_shape(path, pos_field, root_pos, (T, 3))
    require_shape(path, quat_field, root_quat_wxyz, (T, 4))
    for field, arr in ((pos_field, root_pos), (quat_field, root_quat_wxyz), (joint_field, joint_pos)):
        require_finite(path, field, arr)
    root_quat = repair_quaternions(path, quat_field, root_quat_wxyz)
    joint_pos, report = apply_limit_policy(path, joint_pos, on_limit)  # type: ignore[arg-type]
    return MotionClip(
        fps=fps,
        root_pos=root_pos,
        root_quat=root_quat,
        joint_pos=joint_pos,
        name=path.stem if name is None else name,
        source=str(path) if source is None else source,
        meta={**(meta or {}), "format": fmt, "limit_violations": report.frames_outside},
    )
