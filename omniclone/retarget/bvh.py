"""BVH motion capture files: hierarchy, channels and vectorised forward kinematics.

Any hierarchy (several roots included), any rotation order per joint, position channels on any
joint (they replace the OFFSET on their axes), End Sites as joints named `<parent>_End`. The frame
data are parsed in one numpy call; forward kinematics runs over all frames at once. A file that
holds more or fewer frames than its header says is read as it is, with a warning.

Checked libraries: pybvh 0.9 refuses position channels on non-root joints and any frame-count
mismatch; bvhio builds one Python object per joint and frame. Neither fits, hence this reader.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from omniclone.motion.validate import MotionFormatError, MotionWarning

_AXIS = {"X": 0, "Y": 1, "Z": 2}


@dataclass(frozen=True)
class BvhJoint:
    name: str
    parent: int  # index of the parent joint, -1 for a root
    offset: np.ndarray  # (3,) in file units
    channels: tuple[str, ...]  # e.g. ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
    first_channel: int  # column of channels[0] in a frame row


@dataclass(frozen=True)
class Bvh:
    """A parsed BVH file: joints in file order (parents before children) and the raw channel values."""

    path: str
    joints: tuple[BvhJoint, ...]
    frame_time: float
    motion: np.ndarray  # (T, C) channel values, rotations in degrees
    header_frames: int

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def num_frames(self) -> int:
        return int(self.motion.shape[0])

    def with_offsets(self, offsets: np.ndarray, root_translation_scale: float = 1.0) -> "Bvh":
        """The same motion on other bone offsets (J, 3); position channels scaled by `root_translation_scale`.

        Used to make operators of other sizes and proportions performing the same joint rotations.
        """
        offsets = np.asarray(offsets, dtype=np.float64)
        joints = tuple(
            BvhJoint(j.name, j.parent, offsets[i].copy(), j.channels, j.first_channel) for i, j in enumerate(self.joints)
        )
        motion = self.motion.copy()
        for j in self.joints:
            for c, ch in enumerate(j.channels):
                if ch.endswith("position"):
                    motion[:, j.first_channel + c] *= root_translation_scale
        return Bvh(self.path, joints, self.frame_time, motion, self.header_frames)

    def forward_kinematics(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions (T, J, 3) in file units and axes, and world rotations (T, J, 3, 3), all frames at once."""
        T = self.num_frames
        J = len(self.joints)
        pos = np.empty((T, J, 3))
        rot = np.empty((T, J, 3, 3))
        eye = np.broadcast_to(np.eye(3), (T, 3, 3))
        for i, joint in enumerate(self.joints):
            local_t = np.broadcast_to(joint.offset, (T, 3)).copy()
            local_r = None
            for c, ch in enumerate(joint.channels):
                values = self.motion[:, joint.first_channel + c]
                axis = _AXIS[ch[0].upper()]
                if ch.endswith("position"):
                    local_t[:, axis] = values
                else:
                    r = _axis_rotation(axis, np.deg2rad(values))
                    local_r = r if local_r is None else local_r @ r
            if local_r is None:
                local_r = eye
            if joint.parent < 0:
                pos[:, i] = local_t
                rot[:, i] = local_r
            else:
                parent_r = rot[:, joint.parent]
                pos[:, i] = pos[:, joint.parent] + np.einsum("tij,tj->ti", parent_r, local_t)
                rot[:, i] = parent_r @ local_r
        return pos, rot


def _axis_rotation(axis: int, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(angle.shape + (3, 3))
    a, b = [(1, 2), (2, 0), (0, 1)][axis]
    out[..., axis, axis] = 1.0
    out[..., a, a] = c
    out[..., b, b] = c
    out[..., a, b] = -s
    out[..., b, a] = s
    return out


def read_bvh(path: str | Path) -> Bvh:
    """Parse a BVH file; errors name the file, the line and what was expected."""
    path = Path(path)
    try:
        text = path.read_text(errors="replace")
    except OSError as exc:
        raise MotionFormatError(path, "file", f"cannot be read ({exc})", "a readable .bvh file") from exc
    lines = text.splitlines()
    motion_at = next((i for i, ln in enumerate(lines) if ln.strip().upper() == "MOTION"), None)
    if not text.lstrip().upper().startswith("HIERARCHY") or motion_at is None:
        raise MotionFormatError(path, "file", "no HIERARCHY ... MOTION sections", "a BVH file")
    joints, num_channels = _parse_hierarchy(path, "\n".join(lines[:motion_at]))
    motion_lines = lines[motion_at + 1 :]
    header_line = motion_at + 1  # 1-based number of the MOTION line
    frames, frame_time, data_start = _parse_motion_header(path, motion_lines, header_line)
    data_lines = [ln for ln in motion_lines[data_start:] if ln.strip()]
    values = np.array(" ".join(data_lines).split(), dtype=np.float64) if data_lines else np.zeros(0)
    if values.size != len(data_lines) * num_channels:
        for k, ln in enumerate(motion_lines[data_start:]):
            if ln.strip() and len(ln.split()) != num_channels:
                lineno = header_line + data_start + k + 1
                raise MotionFormatError(path, f"line {lineno}", f"{len(ln.split())} values", f"{num_channels} channel values per frame")
    motion = values.reshape(len(data_lines), num_channels)
    if motion.shape[0] == 0:
        raise MotionFormatError(path, "MOTION", "no frames", "at least one frame of channel values")
    if not np.all(np.isfinite(motion)):
        row = int(np.argwhere(~np.isfinite(motion))[0, 0])
        raise MotionFormatError(path, f"frame {row}", "non-finite channel value", "finite numbers")
    if frames != motion.shape[0]:
        warnings.warn(
            f"{path}: header says {frames} frames but the file holds {motion.shape[0]}; reading {motion.shape[0]}",
            MotionWarning,
            stacklevel=2,
        )
    return Bvh(str(path), tuple(joints), frame_time, motion, frames)


def _parse_hierarchy(path: Path, header: str) -> tuple[list[BvhJoint], int]:
    tokens = header.split()
    joints: list[BvhJoint] = []
    stack: list[int] = []  # open joint blocks (-2 marks an End Site block)
    pending: dict | None = None  # the joint whose OFFSET / CHANNELS are being read
    column = 0
    i = 1  # after HIERARCHY

    def close_pending() -> None:
        nonlocal pending, column
        if pending is not None:
            if pending["offset"] is None:
                raise MotionFormatError(path, f"joint {pending['name']}", "no OFFSET", "OFFSET x y z")
            joints.append(BvhJoint(pending["name"], pending["parent"], pending["offset"], pending["channels"], column))
            column += len(pending["channels"])
            stack.append(len(joints) - 1)
            pending = None

    try:
        while i < len(tokens):
            tok = tokens[i]
            if tok in ("ROOT", "JOINT"):
                close_pending()
                if tok == "ROOT" and stack:
                    raise MotionFormatError(path, "ROOT", "inside another joint", "ROOT at the top level")
                parent = next((s for s in reversed(stack) if s >= 0), -1) if tok == "JOINT" else -1
                if tok == "JOINT" and not stack:
                    raise MotionFormatError(path, f"JOINT {tokens[i + 1]}", "outside any ROOT", "JOINT inside a ROOT block")
                pending = {"name": tokens[i + 1], "parent": parent, "offset": None, "channels": ()}
                i += 2
            elif tok == "End":
                close_pending()
                parent = stack[-1]
                site = {"name": f"{joints[parent].name}_End", "parent": parent, "offset": None, "channels": ()}
                pending = site
                i += 2  # "End Site"
            elif tok == "{":
                i += 1
            elif tok == "OFFSET":
                pending["offset"] = np.array([float(v) for v in tokens[i + 1 : i + 4]])
                i += 4
            elif tok == "CHANNELS":
                n = int(tokens[i + 1])
                channels = tuple(tokens[i + 2 : i + 2 + n])
                bad = [c for c in channels if not re.fullmatch(r"[XYZxyz](position|rotation)", c)]
                if bad:
                    raise MotionFormatError(path, f"joint {pending['name']} CHANNELS", f"unknown channels {bad}", "Xposition ... Zrotation")
                pending["channels"] = channels
                i += 2 + n
            elif tok == "}":
                close_pending()
                if not stack:
                    raise MotionFormatError(path, "HIERARCHY", "unbalanced '}'", "matching braces")
                stack.pop()
                i += 1
            else:
                raise MotionFormatError(path, "HIERARCHY", f"unexpected token {tok!r}", "ROOT, JOINT, End Site, OFFSET, CHANNELS, braces")
    except (IndexError, ValueError, TypeError) as exc:
        if isinstance(exc, MotionFormatError):
            raise
        raise MotionFormatError(path, "HIERARCHY", f"malformed near token {i} ({exc})", "a valid BVH hierarchy") from exc
    close_pending()
    if stack:
        raise MotionFormatError(path, "HIERARCHY", f"{len(stack)} unclosed blocks", "matching braces")
    if not joints:
        raise MotionFormatError(path, "HIERARCHY", "no joints", "a ROOT joint")
    return joints, column


def _parse_motion_header(path: Path, lines: list[str], first_line: int) -> tuple[int, float, int]:
    frames = frame_time = None
    k = 0
    while k < len(lines) and (frames is None or frame_time is None):
        ln = lines[k].strip()
        if ln.lower().startswith("frames:"):
            frames = int(ln.split(":", 1)[1])
        elif ln.lower().startswith("frame time:"):
            frame_time = float(ln.split(":", 1)[1])
        elif ln:
            raise MotionFormatError(path, f"line {first_line + k + 1}", f"{ln[:40]!r}", "'Frames: N' and 'Frame Time: dt'")
        k += 1
    if frames is None or frame_time is None:
        raise MotionFormatError(path, "MOTION", "missing Frames or Frame Time", "'Frames: N' and 'Frame Time: dt'")
    if not np.isfinite(frame_time) or frame_time <= 0:
        raise MotionFormatError(path, "Frame Time", f"{frame_time}", "a positive number of seconds")
    return frames, frame_time, k
