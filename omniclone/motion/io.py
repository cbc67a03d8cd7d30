"""Load and save motion files in any supported format; the format is detected from the file, or named."""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Literal

from omniclone.motion.clip import MotionClip
from omniclone.motion.formats import gmr_pkl, lafan_csv, mjlab_npz, omniclone_npz
from omniclone.motion.validate import MotionFormatError

MotionFormat = Literal["lafan_csv", "mjlab_npz", "gmr_pkl", "omniclone_npz"]
FORMATS: tuple[str, ...] = ("lafan_csv", "mjlab_npz", "gmr_pkl", "omniclone_npz")
_READERS = {"lafan_csv": lafan_csv.read, "mjlab_npz": mjlab_npz.read, "gmr_pkl": gmr_pkl.read, "omniclone_npz": omniclone_npz.read}
_WRITERS = {"lafan_csv": lafan_csv.write, "mjlab_npz": mjlab_npz.write, "gmr_pkl": gmr_pkl.write, "omniclone_npz": omniclone_npz.write}


def detect_format(path: str | Path) -> str:
    """The format of an existing motion file, from its contents (npz keys) and extension."""
    path = Path(path)
    if not path.is_file():
        raise MotionFormatError(path, "file", "does not exist", "a motion file (.csv, .npz, .pkl)")
    if path.stat().st_size == 0:
        raise MotionFormatError(path, "file", "is empty", "a motion file (.csv, .npz, .pkl)")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return "lafan_csv"
    if suffix in (".pkl", ".pickle"):
        return "gmr_pkl"
    if suffix == ".npz" or zipfile.is_zipfile(path):
        try:
            with zipfile.ZipFile(path) as zf:
                keys = {name.removesuffix(".npy") for name in zf.namelist()}
        except zipfile.BadZipFile as exc:
            raise MotionFormatError(path, "file", f"not a complete npz archive ({exc})", "a .npz file") from exc
        if "omniclone_version" in keys:
            return "omniclone_npz"
        if "body_pos_w" in keys:
            return "mjlab_npz"
        raise MotionFormatError(path, "keys", f"npz with keys {sorted(keys)}", "an OmniClone or mjlab motion npz")
    raise MotionFormatError(path, "extension", f"unknown suffix {suffix!r}", "one of .csv, .npz, .pkl, or pass format=")


def load_motion(
    path: str | Path,
    *,
    format: str | None = None,
    fps: float | None = None,
    on_limit: str = "report",
    source_fps: float | None = None,
) -> MotionClip:
    """Read a motion file. `fps` resamples after reading; `source_fps` overrides the rate of formats
    that do not store one (LAFAN1 CSV: 30 fps); `on_limit` is report, clamp or error."""
    fmt = format or detect_format(path)
    if fmt not in _READERS:
        raise ValueError(f"unknown motion format {fmt!r}; choose from {FORMATS}")
    if fmt == "lafan_csv":
        clip = lafan_csv.read(path, fps=source_fps or lafan_csv.DEFAULT_FPS, on_limit=on_limit)
    else:
        if source_fps is not None:
            raise ValueError(f"{path}: source_fps applies only to formats without a stored rate (lafan_csv)")
        clip = _READERS[fmt](path, on_limit=on_limit)
    return clip.resample(fps) if fps else clip


def format_for_output(path: str | Path) -> str:
    """The format a new file gets from its name: .csv LAFAN1, .pkl GMR, *.mjlab.npz or *_mjlab.npz mjlab, other .npz ours."""
    path = Path(path)
    name = path.name.lower()
    if name.endswith(".csv"):
        return "lafan_csv"
    if name.endswith((".pkl", ".pickle")):
        return "gmr_pkl"
    if name.endswith((".mjlab.npz", "_mjlab.npz")):
        return "mjlab_npz"
    if name.endswith(".npz"):
        return "omniclone_npz"
    raise ValueError(f"{path}: cannot tell the output format from the name; use .csv, .pkl, .npz or .mjlab.npz, or pass format=")


def save_motion(clip: MotionClip, path: str | Path, *, format: str | None = None) -> Path:
    """Write a clip; the format comes from the name unless given."""
    path = Path(path)
    fmt = format or format_for_output(path)
    if fmt not in _WRITERS:
        raise ValueError(f"unknown motion format {fmt!r}; choose from {FORMATS}")
    path.parent.mkdir(parents=True, exist_ok=True)
    _WRITERS[fmt](clip, path)
    return path
