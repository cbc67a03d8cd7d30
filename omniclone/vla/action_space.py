"""Which columns of the whole-body command a policy predicts, and the plan vector they fill.

A policy's action is a subset of `omniclone_g1`'s command (`collect.layout.ACTION_NAMES`: 29 joint
positions, 12 hand joints, the waist quaternion, 2 head joints), optionally followed by base
commands some VLAs emit (GR00T's G1 embodiment: a pelvis height and a planar velocity command).
Inside the bridge every step is a *plan vector* of `PLAN_DIM` values in `PLAN_NAMES` order; columns
the policy does not predict keep the value of the plan in force (they continue what the robot was
tracking), base columns are NaN when nobody commands them.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from omniclone import rotations as rot
from omniclone.collect.layout import ACTION_NAMES, GROUPS, STATE_DIM
from omniclone.embodiment.g1 import NUM_JOINTS

BASE_HEIGHT_KEY: str = "base.height"  # pelvis height above the floor (m)
BASE_VELOCITY_KEYS: tuple[str, ...] = ("base.vx", "base.vy", "base.vyaw")  # heading frame: m/s, m/s, rad/s
BASE_KEYS: tuple[str, ...] = (BASE_HEIGHT_KEY, *BASE_VELOCITY_KEYS)
# Base-command groups as GR00T's G1 embodiment names them (modality keys), in vector order.
BASE_GROUPS: dict[str, tuple[str, ...]] = {
    "base_height_command": (BASE_HEIGHT_KEY,),
    "navigate_command": BASE_VELOCITY_KEYS,
}

PLAN_NAMES: tuple[str, ...] = ACTION_NAMES + BASE_KEYS
PLAN_DIM: int = len(PLAN_NAMES)  # 51
PLAN_INDEX: dict[str, int] = {name: i for i, name in enumerate(PLAN_NAMES)}

JOINTS = slice(0, NUM_JOINTS)  # 0:29
HANDS = slice(GROUPS["left_hand"][0], GROUPS["right_hand"][1])  # 29:41
WAIST_QUAT = slice(*GROUPS["waist_orientation"])  # 41:45
HEAD = slice(*GROUPS["head"])  # 45:47
BASE_HEIGHT = PLAN_INDEX[BASE_HEIGHT_KEY]
BASE_VELOCITY = slice(PLAN_INDEX[BASE_VELOCITY_KEYS[0]], PLAN_INDEX[BASE_VELOCITY_KEYS[-1]] + 1)


class ActionSpaceError(ValueError):
    """Action names a policy declares that the G1 command cannot take."""


def group_names(groups: Iterable[str]) -> tuple[str, ...]:
    """The command names of body-part groups (`collect.layout.GROUPS` or `BASE_GROUPS`), in the order given."""
    names: list[str] = []
    for group in groups:
        if group in GROUPS:
            start, end = GROUPS[group]
            names.extend(ACTION_NAMES[start:end])
        elif group in BASE_GROUPS:
            names.extend(BASE_GROUPS[group])
        else:
            known = ", ".join([*GROUPS, *BASE_GROUPS])
            raise ActionSpaceError(f"unknown action group {group!r}; expected one of: {known}")
    return tuple(names)


class ActionSpace:
    """The columns of a policy's action vector, each mapped to its plan column."""

    def __init__(self, names: Sequence[str]) -> None:
        names = tuple(str(n) for n in names)
        unknown = [n for n in names if n not in PLAN_INDEX]
        if unknown:
            shown = ", ".join(repr(n) for n in unknown[:4]) + (f" and {len(unknown) - 4} more" if len(unknown) > 4 else "")
            raise ActionSpaceError(
                f"policy action names {shown} are not part of the omniclone_g1 command "
                f"(expected names of collect.layout.ACTION_NAMES or {', '.join(BASE_KEYS)})"
            )
        if len(set(names)) != len(names):
            raise ActionSpaceError("policy action names repeat a name")
        if not names:
            raise ActionSpaceError("policy declares no action names")
        self.names = names
        self.columns = np.array([PLAN_INDEX[n] for n in names], dtype=np.int64)
        present = set(self.columns.tolist())
        quat = set(range(WAIST_QUAT.start, WAIST_QUAT.stop))
        if present & quat and not quat <= present:
            raise ActionSpaceError("policy predicts part of the waist quaternion: expected all of waist.qw, waist.qx, waist.qy, waist.qz or none")
        self.has_waist_quat = quat <= present
        self.has_base_height = BASE_HEIGHT in present
        velocity = set(range(BASE_VELOCITY.start, BASE_VELOCITY.stop))
        if present & velocity and not velocity <= present:
            raise ActionSpaceError(f"policy predicts part of the base velocity: expected all of {', '.join(BASE_VELOCITY_KEYS)} or none")
        self.has_base_velocity = velocity <= present

    @classmethod
    def full(cls) -> "ActionSpace":
        """The `omniclone_g1` action as recorded: the 47 command values, no base commands."""
        return cls(ACTION_NAMES)

    @property
    def dim(self) -> int:
        return len(self.names)

    def expand(self, chunk: np.ndarray, fill: np.ndarray) -> np.ndarray:
        """Plan vectors (T, PLAN_DIM) of a policy chunk (T, dim); other columns from `fill` (T, PLAN_DIM) or (PLAN_DIM,)."""
        chunk = np.asarray(chunk, dtype=np.float64)
        out = np.array(np.broadcast_to(fill, (chunk.shape[0], PLAN_DIM)), dtype=np.float64)
        out[:, self.columns] = chunk
        if self.has_waist_quat:
            out[:, WAIST_QUAT] = rot.quat_canonical(rot.quat_normalize(out[:, WAIST_QUAT]))
        return out

    def __repr__(self) -> str:
        return f"ActionSpace({self.dim} columns)"


def command_plan_vector(command_vector: np.ndarray) -> np.ndarray:
    """A plan vector from a 47-value command (no base commands: NaN)."""
    v = np.asarray(command_vector, dtype=np.float64)
    if v.shape != (STATE_DIM,):
        raise ValueError(f"command vector: expected shape ({STATE_DIM},), got {v.shape}")
    return np.concatenate([v, np.full(len(BASE_KEYS), np.nan)])
