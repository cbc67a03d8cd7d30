"""Human motion in one form for every source: joint positions (T, J, 3) in metres, world z up.

`load_human_motion` reads BVH (any rig, units from the bone lengths unless given, any up axis) and
joint-position npz files (what SMPL-X/AMASS pipelines and body-tracking headsets export), detects
the skeleton and returns a `HumanMotion`. `HumanFrame` is one instant, as a live stream delivers it.
"""

from __future__ import annotations

import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from omniclone.motion.validate import MotionFormatError, MotionWarning
from omniclone.retarget.bvh import Bvh, read_bvh
from omniclone.retarget.skeleton import KP, NUM_KEYPOINTS, HumanSkeleton, get_skeleton

# Length units a file may use, in metres ("cmu": the CMU ASF unit, 1/0.45 inch).
UNITS: dict[str, float] = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "cmu": 0.0254 / 0.45, "ft": 0.3048}
# Hip joint to ankle joint of an adult, metres: the bone length that decides the unit of a file.
TYPICAL_LEG_LENGTH_M = 0.83


@dataclass(frozen=True)
class HumanFrame:
    """One instant of a human body: joint positions (J, 3) in metres, world z up, named by `joint_names`.

    `valid` (J,) marks joints the tracker saw this instant; `orientations` (J, 4, w x y z) are optional.
    """

    positions: np.ndarray
    joint_names: tuple[str, ...]
    valid: np.ndarray | None = None
    orientations: np.ndarray | None = None


@dataclass(eq=False)
class HumanMotion:
    """A human motion: fps, joint names, positions (T, J, 3) in metres (world frame, z up, floor near z = 0)."""

    fps: float
    joint_names: tuple[str, ...]
    positions: np.ndarray
    skeleton: HumanSkeleton
    name: str = ""
    source: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.positions = np.ascontiguousarray(self.positions, dtype=np.float64)
        self.joint_names = tuple(self.joint_names)
        if self.positions.ndim != 3 or self.positions.shape[1:] != (len(self.joint_names), 3) or len(self.positions) < 1:
            raise ValueError(f"HumanMotion {self.name!r}: positions {self.positions.shape}, expected (T, {len(self.joint_names)}, 3)")
        if not np.isfinite(self.fps) or self.fps <= 0:
            raise ValueError(f"HumanMotion {self.name!r}: fps must be positive, got {self.fps}")
        self._kp_index = self.skeleton.keypoint_indices(self.joint_names)

    @property
    def num_frames(self) -> int:
        return int(self.positions.shape[0])

    @property
    def duration(self) -> float:
        return (self.num_frames - 1) / self.fps

    def keypoints(self) -> np.ndarray:
        """(T, K, 3) canonical key points (`skeleton.KEYPOINTS`), NaN where the rig has none."""
        out = np.full((self.num_frames, NUM_KEYPOINTS, 3), np.nan)
        have = self._kp_index >= 0
        out[:, have] = self.positions[:, self._kp_index[have]]
        return out

    def frame(self, index: int) -> HumanFrame:
        return HumanFrame(self.positions[index].copy(), self.joint_names)

    def resample(self, fps: float) -> "HumanMotion":
        """Positions linearly interpolated to another frame rate over the same time span."""
        n = int(np.floor(self.duration * fps + 1e-6)) + 1
        x = np.clip(np.arange(n) / fps * self.fps, 0.0, self.num_frames - 1)
        lo = np.floor(x).astype(np.int64)
        hi = np.minimum(lo + 1, self.num_frames - 1)
        w = (x - lo)[:, None, None]
        positions = (1 - w) * self.positions[lo] + w * self.positions[hi]
        return HumanMotion(fps, self.joint_names, positions, self.skeleton, self.name, self.source, dict(self.meta))

    def scaled(self, factor: float) -> "HumanMotion":
        """The motion of a uniformly larger (factor > 1) or smaller person: positions scaled about the origin."""
        return HumanMotion(self.fps, self.joint_names, self.positions * factor, self.skeleton, self.name, self.source, dict(self.meta))

    def __getitem__(self, index: slice) -> "HumanMotion":
        """Frames `index` (a slice) as a new motion."""
        if not isinstance(index, slice):
            raise TypeError("HumanMotion supports slicing only, e.g. motion[10:100]")
        positions = self.positions[index]
        if len(positions) == 0:
            raise ValueError(f"slice {index} of a {self.num_frames}-frame motion is empty")
        return HumanMotion(self.fps, self.joint_names, positions, self.skeleton, self.name, self.source, dict(self.meta))

    def leading_reference_frames(self, jump_m: float = 0.15) -> int:
        """How many first frames are a separate reference pose (CMU files open with a T-pose, then cut to the motion).

        A cut is a key-point jump of more than `jump_m` between consecutive frames within the first second.
        """
        k = self.keypoints()[: int(self.fps) + 1]
        if len(k) < 2:
            return 0
        jump = np.nanmax(np.linalg.norm(np.diff(k, axis=0), axis=-1), axis=1)
        cuts = np.flatnonzero(jump > jump_m)
        return int(cuts[-1]) + 1 if cuts.size else 0

    def standing_height(self, frame: int = 0) -> float:
        """Floor to head top at `frame` as if standing straight: ankle height + shank + thigh + trunk + neck + head (m)."""
        k = self.keypoints()[frame]
        return float(standing_height(k))


def standing_height(k: np.ndarray) -> float:
    """Sum of the vertical chain floor-ankle-knee-hip-neck-head of key points (K, 3), one side averaged."""
    mid_hip = 0.5 * (k[KP["left_hip"]] + k[KP["right_hip"]])
    legs = []
    for side in ("left", "right"):
        hip, knee, ankle = k[KP[f"{side}_hip"]], k[KP[f"{side}_knee"]], k[KP[f"{side}_ankle"]]
        legs.append(np.linalg.norm(hip - knee) + np.linalg.norm(knee - ankle) + ankle[2])
    top = k[KP["head"]] if np.all(np.isfinite(k[KP["head"]])) else k[KP["neck"]]
    # the head key point of most rigs is the skull base; the crown sits ~0.12 m above it on an adult
    crown = 0.12 if np.all(np.isfinite(k[KP["head"]])) else 0.25
    return float(np.mean(legs) + np.linalg.norm(top - mid_hip) + crown)


def load_human_motion(
    path: str | Path,
    *,
    skeleton: str | HumanSkeleton = "auto",
    units: str | float | None = None,
    up: str | None = None,
) -> HumanMotion:
    """Read a human motion file (.bvh, or .npz with `positions` (T, J, 3), `joint_names`, `fps`).

    `skeleton`: auto (detected from the joint names) or cmu, lafan1, mixamo, biovision, canonical.
    `units`: a name of `UNITS` or metres per file unit; default from the bone lengths.
    `up`: the file's up axis (+y, -z, ...); default from the body (hips to neck).
    """
    path = Path(path)
    if not path.is_file():
        raise MotionFormatError(path, "file", "does not exist", "a .bvh or .npz human motion file")
    suffix = path.suffix.lower()
    if suffix == ".bvh":
        return human_motion_from_bvh(read_bvh(path), skeleton=skeleton, units=units, up=up)
    if suffix == ".npz" or zipfile.is_zipfile(path):
        return _read_positions_npz(path, skeleton=skeleton, units=units, up=up)
    raise MotionFormatError(path, "extension", f"unknown suffix {suffix!r}", ".bvh or .npz (joint positions)")


def human_motion_from_bvh(
    bvh: Bvh, *, skeleton: str | HumanSkeleton = "auto", units: str | float | None = None, up: str | None = None
) -> HumanMotion:
    """A parsed BVH as a HumanMotion in metres, z up (forward kinematics over all frames)."""
    names = bvh.joint_names
    rig = _skeleton_for(bvh.path, skeleton, names)
    positions, _ = bvh.forward_kinematics()
    scale, unit_name = _resolve_units(bvh.path, units, _rest_leg_length(bvh, rig))
    positions = _to_z_up(bvh.path, positions * scale, rig, names, up)
    fps = _snap_fps(bvh.fps)
    meta = {"format": "bvh", "units": unit_name, "metres_per_unit": scale, "header_frames": bvh.header_frames, "skeleton": rig.name}
    return HumanMotion(fps, names, positions, rig, Path(bvh.path).stem, bvh.path, meta)


def _skeleton_for(path, skeleton, names) -> HumanSkeleton:
    try:
        return get_skeleton(skeleton, names)
    except ValueError as exc:
        raise MotionFormatError(path, "skeleton", str(exc), "a rig of cmu, lafan1, mixamo, biovision or canonical joint names") from exc


def _rest_leg_length(bvh: Bvh, rig: HumanSkeleton) -> float:
    """Hip-to-ankle bone length (file units) from the OFFSETs of the header, both legs averaged."""
    idx = rig.keypoint_indices(bvh.joint_names)
    lengths = []
    for side in ("left", "right"):
        hip, ankle = idx[KP[f"{side}_hip"]], idx[KP[f"{side}_ankle"]]
        j, total = ankle, 0.0
        while j >= 0 and j != hip:
            total += float(np.linalg.norm(bvh.joints[j].offset))
            j = bvh.joints[j].parent
        if j == hip:
            lengths.append(total)
    if not lengths or not np.mean(lengths) > 0:
        raise MotionFormatError(bvh.path, "HIERARCHY", "cannot measure the legs (hip is not an ancestor of the ankle)", "a humanoid hierarchy")
    return float(np.mean(lengths))


def _resolve_units(path, units: str | float | None, leg_length: float) -> tuple[float, str]:
    """Metres per file unit: as given, else the unit that makes the legs closest to an adult's."""
    if units is None or units == "auto":
        name = min(UNITS, key=lambda u: abs(np.log(leg_length * UNITS[u] / TYPICAL_LEG_LENGTH_M)))
        return UNITS[name], name
    if isinstance(units, str):
        if units not in UNITS:
            raise MotionFormatError(path, "units", f"unknown unit {units!r}", f"auto, one of {sorted(UNITS)}, or metres per unit")
        return UNITS[units], units
    value = float(units)
    if not np.isfinite(value) or value <= 0:
        raise MotionFormatError(path, "units", f"{units}", "a positive number of metres per file unit")
    return value, f"{value:g} m"


def _snap_fps(fps: float) -> float:
    """1/0.0083333 -> 120: frame times printed with few digits are meant to be whole rates."""
    nearest = round(fps)
    return float(nearest) if nearest > 0 and abs(fps - nearest) < 1e-3 * fps else float(fps)


def up_axis_rotation(up: str) -> np.ndarray:
    """Rotation (3, 3) taking a frame whose up axis is `up` ("+y", "-z", ...) to z up (a proper rotation)."""
    sign = -1.0 if up.startswith("-") else 1.0
    axis = "xyz".index(up[-1].lower())
    new_z = np.zeros(3)
    new_z[axis] = sign
    new_x = np.zeros(3)
    new_x[(axis + 1) % 3] = 1.0
    new_y = np.cross(new_z, new_x)
    return np.stack([new_x, new_y, new_z])  # rows: the new axes in old coordinates


def _detect_up(positions: np.ndarray, rig: HumanSkeleton, names: tuple[str, ...]) -> str:
    idx = rig.keypoint_indices(names)
    hips = positions[:, [idx[KP["left_hip"]], idx[KP["right_hip"]]]].mean(axis=1)
    neck = positions[:, idx[KP["neck"]]]
    trunk = np.nanmean(neck - hips, axis=0)
    axis = int(np.argmax(np.abs(trunk)))
    return ("+" if trunk[axis] > 0 else "-") + "xyz"[axis]


def _to_z_up(path, positions: np.ndarray, rig: HumanSkeleton, names: tuple[str, ...], up: str | None) -> np.ndarray:
    """Positions rotated so the body's up axis is +z; a mirrored (left-handed) rig gets a warning."""
    axis = up or _detect_up(positions, rig, names)
    if len(axis) == 1:
        axis = "+" + axis
    if len(axis) != 2 or axis[0] not in "+-" or axis[1].lower() not in "xyz":
        raise MotionFormatError(path, "up", f"{up!r}", "+x, -x, +y, -y, +z or -z")
    out = positions @ up_axis_rotation(axis).T
    _warn_if_mirrored(path, out, rig, names)
    return out


def _warn_if_mirrored(path, positions: np.ndarray, rig: HumanSkeleton, names: tuple[str, ...]) -> None:
    """Toes point forward of the ankles; forward is (left hip - right hip) x up. Disagreement means mirrored data."""
    idx = rig.keypoint_indices(names)
    if idx[KP["left_toe"]] < 0:
        return
    lateral = positions[:, idx[KP["left_hip"]]] - positions[:, idx[KP["right_hip"]]]
    forward = np.cross(lateral, np.array([0.0, 0.0, 1.0]))
    toes = positions[:, idx[KP["left_toe"]]] - positions[:, idx[KP["left_ankle"]]]
    if np.mean(np.sum(forward[:, :2] * toes[:, :2], axis=1)) < 0:
        warnings.warn(f"{path}: the toes point backwards for the rig's left/right names: mirrored data or swapped sides", MotionWarning, stacklevel=3)


def _read_positions_npz(path: Path, *, skeleton, units, up) -> HumanMotion:
    try:
        with np.load(path, allow_pickle=False) as data:
            files = set(data.files)
            for key in ("positions", "joint_names", "fps"):
                if key not in files:
                    raise MotionFormatError(path, key, "missing", "positions (T, J, 3), joint_names (J,), fps")
            positions = np.asarray(data["positions"], dtype=np.float64)
            names = tuple(str(n) for n in data["joint_names"])
            fps = float(np.asarray(data["fps"]).reshape(-1)[0])
            file_units = str(data["units"]) if "units" in files else None
            file_up = str(data["up"]) if "up" in files else None
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as exc:
        if isinstance(exc, MotionFormatError):
            raise
        raise MotionFormatError(path, "file", f"not a readable npz archive ({exc})", "a complete .npz file") from exc
    if positions.ndim != 3 or positions.shape[1:] != (len(names), 3) or len(positions) == 0:
        raise MotionFormatError(path, "positions", f"shape {positions.shape}", f"(T, {len(names)}, 3) for {len(names)} joint_names")
    if not np.isfinite(fps) or fps <= 0:
        raise MotionFormatError(path, "fps", f"{fps}", "a positive number")
    bad = ~np.isfinite(positions)
    if bad.any():
        frame, joint = (int(v) for v in np.argwhere(bad)[0][:2])
        raise MotionFormatError(path, "positions", f"non-finite value at frame {frame}, joint {names[joint]}", "finite numbers")
    rig = _skeleton_for(path, skeleton, names)
    idx = rig.keypoint_indices(names)
    legs = positions[0, idx[[KP["left_hip"], KP["left_knee"]]]], positions[0, idx[[KP["left_knee"], KP["left_ankle"]]]]
    leg_length = float(sum(np.linalg.norm(a - b) for a, b in legs))
    scale, unit_name = _resolve_units(path, units if units is not None else file_units, leg_length)
    positions = _to_z_up(path, positions * scale, rig, names, up or file_up)
    meta = {"format": "positions_npz", "units": unit_name, "metres_per_unit": scale, "skeleton": rig.name}
    return HumanMotion(fps, names, positions, rig, path.stem, str(path), meta)
