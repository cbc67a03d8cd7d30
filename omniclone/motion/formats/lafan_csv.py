"""LAFAN1-G1 CSV (Unitree's retargeted LAFAN1): one row per frame, no header, 36 columns:
root position xyz (m), root quaternion **x y z w**, 29 joint angles (rad) in SDK order. 30 fps."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.g1 import NUM_JOINTS
from omniclone.motion.clip import MotionClip
from omniclone.motion.formats._checked import checked_clip
from omniclone.motion.validate import MotionFormatError, require_finite

NUM_COLUMNS = 3 + 4 + NUM_JOINTS
DEFAULT_FPS = 30.0


def read(path: str | Path, *, fps: float = DEFAULT_FPS, on_limit: str = "report") -> MotionClip:
    path = Path(path)
    raw = path.read_bytes()
    lines = [line for line in raw.splitlines() if line.strip()]
    if not lines:
        raise MotionFormatError(path, "rows", "the file is empty", f"rows of {NUM_COLUMNS} comma-separated numbers")
    counts = np.array([line.count(b",") + 1 for line in lines])
    bad = np.flatnonzero(counts != NUM_COLUMNS)
    if bad.size:
        row = int(bad[0])
        hint = " (truncated last row?)" if 0 < row == len(lines) - 1 and counts[row] < NUM_COLUMNS else ""
        raise MotionFormatError(
            path, f"row {row + 1}", f"{counts[row]} columns{hint}", f"{NUM_COLUMNS}: root xyz, quat xyzw, {NUM_JOINTS} joints"
        )
    try:
        data = np.array(b",".join(lines).split(b","), dtype=np.float64).reshape(len(lines), NUM_COLUMNS)
    except ValueError as exc:
        raise MotionFormatError(path, "values", f"not all values are numbers ({exc})", "decimal numbers") from exc
    require_finite(path, "values", data, row_offset=1)
    return checked_clip(
        path,
        fps=fps,
        root_pos=data[:, 0:3],
        root_quat_wxyz=rot.xyzw_to_wxyz(data[:, 3:7]),
        joint_pos=data[:, 7:],
        fields=("root position (columns 1-3)", "root quaternion (columns 4-7)", "joint angles (columns 8-36)"),
        fmt="lafan_csv",
        on_limit=on_limit,
    )


def write(clip: MotionClip, path: str | Path) -> None:
    """Write at the clip's own rate (LAFAN1-G1 files are 30 fps; resample first to match)."""
    data = np.concatenate([clip.root_pos, rot.wxyz_to_xyzw(clip.root_quat), clip.joint_pos], axis=1)
    np.savetxt(path, data, delimiter=",", fmt="%.6f")
