"""GMR (General Motion Retargeting) pickle: a dict with `fps, root_pos, root_rot` (**x y z w**), `dof_pos`,
and optionally `local_body_pos, link_body_list`. Read with a restricted unpickler: a motion file
may hold arrays and plain containers, never code."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np

from omniclone import rotations as rot
from omniclone.motion.clip import MotionClip
from omniclone.motion.formats._checked import checked_clip
from omniclone.motion.validate import MotionFormatError, require_fps

_ALLOWED = {
    ("builtins", "dict"),
    ("builtins", "list"),
    ("builtins", "tuple"),
    ("builtins", "str"),
    ("builtins", "float"),
    ("builtins", "int"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
    ("numpy._core.numeric", "_frombuffer"),
    ("numpy.core.numeric", "_frombuffer"),
}


class _ArraysOnlyUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        if (module, name) in _ALLOWED:
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"refusing to load {module}.{name} from a motion file")


def read(path: str | Path, *, on_limit: str = "report") -> MotionClip:
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            data = _ArraysOnlyUnpickler(fh).load()
    except (pickle.UnpicklingError, EOFError, AttributeError, ValueError) as exc:
        raise MotionFormatError(path, "file", f"not a readable GMR pickle ({exc})", "a pickled dict of arrays") from exc
    if not isinstance(data, dict):
        raise MotionFormatError(path, "file", f"holds a {type(data).__name__}", "a dict with fps, root_pos, root_rot, dof_pos")
    missing = [k for k in ("fps", "root_pos", "root_rot", "dof_pos") if k not in data]
    if missing:
        raise MotionFormatError(path, "keys", f"missing {missing}", "fps, root_pos, root_rot (xyzw), dof_pos")
    return checked_clip(
        path,
        fps=require_fps(path, data["fps"]),
        root_pos=data["root_pos"],
        root_quat_wxyz=rot.xyzw_to_wxyz(np.asarray(data["root_rot"], dtype=np.float64)),
        joint_pos=data["dof_pos"],
        fields=("root_pos", "root_rot", "dof_pos"),
        fmt="gmr_pkl",
        on_limit=on_limit,
    )

def write(clip: MotionClip, path: str | Path) -> None:
    data = {
        "fps": clip.fps,
        "root_pos": clip.root_pos.astype(np.float64),
        "root_rot": rot.wxyz_to_xyzw(clip.root_quat).astype(np.float64),
        "dof_pos": clip.joint_pos.astype(np.float64),
        "local_body_pos": None,
        "link_body_list": None,
    }
    with open(path, "wb") as fh:
        pickle.dump(data, fh, protocol=4)
