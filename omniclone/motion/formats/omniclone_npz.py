"""OmniClone's own motion npz: the stored fields of a MotionClip with joint names and a format version."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from omniclone.embodiment.g1 import JOINT_NAMES
from omniclone.motion.clip import MotionClip
from omniclone.motion.formats._checked import checked_clip
from omniclone.motion.validate import MotionFormatError, require_fps

FORMAT_TAG = "omniclone.motion"
FORMAT_VERSION = 1


def read(path: str | Path, *, on_limit: str = "report") -> MotionClip:
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            files = set(data.files)
            version = int(data["omniclone_version"]) if "omniclone_version" in files else None
            if version is None:
                raise MotionFormatError(path, "omniclone_version", "missing", f"an OmniClone motion npz (version {FORMAT_VERSION})")
            if version > FORMAT_VERSION:
                raise MotionFormatError(path, "omniclone_version", f"version {version} is newer than this OmniClone reads", f"<= {FORMAT_VERSION}")
            fps = require_fps(path, data["fps"])
            root_pos = np.asarray(data["root_pos"], dtype=np.float64)
            root_quat = np.asarray(data["root_quat"], dtype=np.float64)
            joint_pos = np.asarray(data["joint_pos"], dtype=np.float64)
            names = tuple(str(n) for n in data["joint_names"]) if "joint_names" in files else JOINT_NAMES
            name = str(data["name"]) if "name" in files else path.stem
            source = str(data["source"]) if "source" in files else str(path)
            meta = json.loads(str(data["meta_json"])) if "meta_json" in files else {}
    except KeyError as exc:
        raise MotionFormatError(path, str(exc), "missing", "fps, root_pos, root_quat, joint_pos") from exc
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as exc:
        if isinstance(exc, MotionFormatError):
            raise
        raise MotionFormatError(path, "file", f"not a readable npz archive ({exc})", "a complete .npz file") from exc
    if names != JOINT_NAMES:
        raise MotionFormatError(path, "joint_names", "differ from the G1 SDK order", "omniclone.embodiment.JOINT_NAMES")
    return checked_clip(
        path,
        fps=fps,
        root_pos=root_pos,
        root_quat_wxyz=root_quat,
        joint_pos=joint_pos,
        fields=("root_pos", "root_quat", "joint_pos"),
        fmt="omniclone_npz",
        on_limit=on_limit,
        name=name,
        source=source,
        meta=meta,
    )

def write(clip: MotionClip, path: str | Path) -> None:
    meta = {k: v for k, v in clip.meta.items() if k not in ("format", "limit_violations")}
    np.savez_compressed(
        path,
        omniclone_version=np.array(FORMAT_VERSION),
        fps=np.array(clip.fps),
        root_pos=clip.root_pos,
        root_quat=clip.root_quat,
        joint_pos=clip.joint_pos,
        joint_names=np.array(JOINT_NAMES),
        name=np.array(clip.name),
        source=np.array(clip.source),
        meta_json=np.array(json.dumps(meta, default=str)),
    )
