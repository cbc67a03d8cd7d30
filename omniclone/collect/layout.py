"""The observation and action layout of `omniclone_g1`, defined once: names, groups, conversions.

`observation.state` (47 values, the paper's layout), in this order:
- 29 whole-body joint positions (rad), SDK order: `<joint>.pos`;
- 12 Inspire hand joint states (closure fraction 0 open .. 1 closed): `<side>_hand_<actuator>.pos`;
- the waist orientation: the pelvis (the G1's floating base, where its main IMU sits) as a unit
  quaternion w x y z in the world frame, canonical (w >= 0): `waist.qw`, `waist.qx`, `waist.qy`, `waist.qz`;
- the 2-DoF head pose (rad): `head_yaw_joint.pos`, `head_pitch_joint.pos`.

`action` mirrors it name for name: the whole-body command (the tracker's reference) — joint
positions, hand targets, waist orientation, head targets — so an episode's action column is the
command stream that replays it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment import head as H
from omniclone.embodiment.g1 import JOINT_NAMES, NUM_JOINTS
from omniclone.embodiment.hands import HAND_DEFAULT, HAND_JOINT_NAMES, NUM_HAND_JOINTS
from omniclone.motion.frame import ReferenceFrame

WAIST_COMPONENTS: tuple[str, ...] = ("qw", "qx", "qy", "qz")

JOINT_KEYS: tuple[str, ...] = tuple(f"{n}.pos" for n in JOINT_NAMES)
HAND_KEYS: tuple[str, ...] = tuple(f"{n}.pos" for n in HAND_JOINT_NAMES)
WAIST_KEYS: tuple[str, ...] = tuple(f"waist.{c}" for c in WAIST_COMPONENTS)
HEAD_KEYS: tuple[str, ...] = tuple(f"{n}.pos" for n in H.HEAD_JOINT_NAMES)

STATE_NAMES: tuple[str, ...] = JOINT_KEYS + HAND_KEYS + WAIST_KEYS + HEAD_KEYS
ACTION_NAMES: tuple[str, ...] = STATE_NAMES  # the command mirrors the state
STATE_DIM: int = len(STATE_NAMES)  # 47

CAMERA_KEY: str = "head"  # observation.images.head
VIDEO_KEY: str = f"observation.images.{CAMERA_KEY}"

_J0, _J1 = 0, NUM_JOINTS
_H0, _H1 = _J1, _J1 + NUM_HAND_JOINTS
_W0, _W1 = _H1, _H1 + 4
_D0, _D1 = _W1, _W1 + 2

# Body-part slices of the state/action vector (GR00T modality groups), in vector order.
GROUPS: dict[str, tuple[int, int]] = {
    "left_leg": (0, 6),
    "right_leg": (6, 12),
    "waist": (12, 15),
    "left_arm": (15, 22),
    "right_arm": (22, 29),
    "left_hand": (_H0, _H0 + 6),
    "right_hand": (_H0 + 6, _H1),
    "waist_orientation": (_W0, _W1),
    "head": (_D0, _D1),
}
QUATERNION_GROUPS: frozenset[str] = frozenset({"waist_orientation"})
GR00T_VIDEO_NAME: str = "ego_view"  # GR00T's name for a humanoid's head camera
GR00T_TASK_KEY: str = "human.task_description"

QUAT_NORM_TOLERANCE: float = 0.05  # a command quaternion further than this from unit norm is malformed


class ActionError(ValueError):
    """A malformed action: wrong keys, non-numeric or non-finite values, a non-unit quaternion."""


@dataclass
class Command:
    """One whole-body command (what an action means), as arrays."""

    joint_pos: np.ndarray  # (29,) rad
    hand_pos: np.ndarray  # (12,) closure fractions
    waist_quat: np.ndarray  # (4,) w x y z, unit, canonical
    head_pos: np.ndarray  # (2,) rad

    def to_vector(self) -> np.ndarray:
        return np.concatenate([self.joint_pos, self.hand_pos, self.waist_quat, self.head_pos])

    def to_dict(self) -> dict[str, float]:
        return dict(zip(ACTION_NAMES, self.to_vector().tolist(), strict=True))

    def copy(self) -> "Command":
        return Command(self.joint_pos.copy(), self.hand_pos.copy(), self.waist_quat.copy(), self.head_pos.copy())


def command_from_vector(v: np.ndarray) -> Command:
    """A `Command` from a 47-vector in `ACTION_NAMES` order (a dataset's action row)."""
    v = np.asarray(v, dtype=np.float64)
    if v.shape != (STATE_DIM,):
        raise ActionError(f"action vector: expected shape ({STATE_DIM},), got {v.shape}")
    return Command(v[_J0:_J1].copy(), v[_H0:_H1].copy(), _unit_quat(v[_W0:_W1], "waist"), v[_D0:_D1].copy())


def parse_action(action: Mapping[str, Any]) -> Command:
    """Validate a LeRobot action dict (exactly `ACTION_NAMES`, finite numbers) and return its `Command`.

    Values may be Python or numpy numbers, 0-d or 1-element arrays or tensors (what `lerobot-replay`
    sends). Raises `ActionError` naming the offending keys.
    """
    if not isinstance(action, Mapping):
        raise ActionError(f"omniclone_g1 action: expected a dict of {STATE_DIM} named values, got {type(action).__name__}")
    keys = set(action)
    missing = [k for k in ACTION_NAMES if k not in keys]
    unknown = sorted(k for k in keys if k not in _ACTION_SET)
    if missing or unknown:
        parts = []
        if missing:
            parts.append(f"missing {len(missing)} key(s): {_preview(missing)}")
        if unknown:
            parts.append(f"unknown key(s): {_preview(unknown)}")
        raise ActionError(f"omniclone_g1 action: {'; '.join(parts)} (expected the {STATE_DIM} names of OmniCloneG1.action_features)")
    values = np.empty(STATE_DIM)
    bad = []
    for i, name in enumerate(ACTION_NAMES):
        try:
            values[i] = _scalar(action[name])
        except (TypeError, ValueError):
            raise ActionError(f"omniclone_g1 action[{name!r}]: expected a number, got {action[name]!r}") from None
        if not math.isfinite(values[i]):
            bad.append(name)
    if bad:
        raise ActionError(f"omniclone_g1 action: non-finite value (NaN or inf) in {_preview(bad)}")
    return command_from_vector(values)


def state_vector(joint_pos: np.ndarray, hand_pos: np.ndarray, waist_quat: np.ndarray, head_pos: np.ndarray) -> np.ndarray:
    """The 47-vector of `observation.state` from its parts (the quaternion made canonical)."""
    return np.concatenate([joint_pos, hand_pos, rot.quat_canonical(rot.quat_normalize(np.asarray(waist_quat, dtype=np.float64))), head_pos])


def frame_to_command(frame: ReferenceFrame) -> Command:
    """A reference frame as the command that asks for it (hands open and the head's default where the frame has none)."""
    return Command(
        np.asarray(frame.joint_pos, dtype=np.float64),
        HAND_DEFAULT.copy() if frame.hand_pos is None else np.asarray(frame.hand_pos, dtype=np.float64),
        rot.quat_canonical(rot.quat_normalize(np.asarray(frame.root_quat, dtype=np.float64))),
        H.HEAD_DEFAULT.copy() if frame.head_pos is None else np.asarray(frame.head_pos, dtype=np.float64),
    )


def default_command(yaw: float = 0.0) -> Command:
    """Standing in the default pose, upright at heading `yaw`, hands open, head at its default."""
    from omniclone.embodiment.g1 import DEFAULT_JOINT_POS

    return Command(DEFAULT_JOINT_POS.copy(), HAND_DEFAULT.copy(), rot.yaw_to_quat(np.array(yaw)).astype(np.float64), H.HEAD_DEFAULT.copy())


def modality(video_keys=None) -> dict:
    """`meta/modality.json` in the GR00T LeRobot layout: state/action slices by body part, video, language.

    `video_keys`: the dataset's video features (None: the head camera's is assumed present)."""

    def groups(original_key: str) -> dict:
        out = {}
        for name, (start, end) in GROUPS.items():
            entry: dict[str, Any] = {"start": start, "end": end, "original_key": original_key, "absolute": True}
            if name in QUATERNION_GROUPS:
                entry["rotation_type"] = "quaternion"
            out[name] = entry
        return out

    return {
        "state": groups("observation.state"),
        "action": groups("action"),
        "video": {GR00T_VIDEO_NAME: {"original_key": VIDEO_KEY}} if video_keys is None or VIDEO_KEY in video_keys else {},
        "annotation": {GR00T_TASK_KEY: {"original_key": "task_index"}},
    }


_ACTION_SET = frozenset(ACTION_NAMES)


def _scalar(value: Any) -> float:
    if hasattr(value, "item") and callable(value.item):  # numpy / torch scalars and 1-element arrays
        return float(value.item())
    return float(value)


def _unit_quat(q: np.ndarray, name: str) -> np.ndarray:
    norm = float(np.linalg.norm(q))
    if not abs(norm - 1.0) <= QUAT_NORM_TOLERANCE:
        raise ActionError(f"omniclone_g1 action: {name} orientation quaternion has norm {norm:.3f}; expected a unit quaternion (w x y z)")
    return rot.quat_canonical(q / norm)


def _preview(names: list[str], n: int = 4) -> str:
    shown = ", ".join(repr(k) for k in names[:n])
    return shown + (f" and {len(names) - n} more" if len(names) > n else "")
