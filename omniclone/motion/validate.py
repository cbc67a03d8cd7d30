"""Checks on motion data at the file boundary: clear errors naming the file, the field and what was expected."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from omniclone.embodiment.g1 import JOINT_NAMES, joint_limits

# |norm - 1| below this is rounding in the file: normalised silently.
QUAT_SILENT_TOLERANCE = 1e-3
# Up to this the quaternion is taken as meant to be unit: normalised with a warning. Beyond: refused.
QUAT_REPAIR_TOLERANCE = 0.1

LimitPolicy = Literal["report", "clamp", "error"]


class MotionFormatError(ValueError):
    """A motion file that cannot be read as what it claims to be."""

    def __init__(self, path: str | Path, field: str, problem: str, expected: str | None = None):
        self.path = str(path)
        self.field = field
        message = f"{path}: {field}: {problem}"
        if expected:
            message += f" (expected {expected})"
        super().__init__(message)


class MotionWarning(UserWarning):
    """Something in a motion file was repaired or is outside the robot's limits."""


def require_finite(path: str | Path, field: str, values: np.ndarray, *, row_offset: int = 0) -> None:
    """Refuse NaN or inf, naming the first frame (row) and column where one sits."""
    bad = ~np.isfinite(values)
    if bad.any():
        where = np.argwhere(bad)[0]
        frame = int(where[0]) + row_offset
        column = ", ".join(str(int(c)) for c in where[1:]) if len(where) > 1 else "-"
        raise MotionFormatError(path, field, f"non-finite value at frame {frame}, column {column}", "finite numbers")


def require_fps(path: str | Path, fps: float) -> float:
    try:
        value = float(np.asarray(fps).reshape(-1)[0])
    except (TypeError, ValueError, IndexError) as exc:
        raise MotionFormatError(path, "fps", f"unreadable value {fps!r}", "a positive number") from exc
    if not np.isfinite(value) or value <= 0:
        raise MotionFormatError(path, "fps", f"got {value}", "a positive number")
    return value


def require_shape(path: str | Path, field: str, values: np.ndarray, shape: tuple[int | None, ...]) -> None:
    ok = values.ndim == len(shape) and all(s is None or s == v for s, v in zip(shape, values.shape))
    if not ok:
        pretty = "(" + ", ".join("T" if s is None else str(s) for s in shape) + ")"
        raise MotionFormatError(path, field, f"shape {values.shape}", f"shape {pretty}")
    if values.shape[0] == 0:
        raise MotionFormatError(path, field, "no frames", "at least one frame")


def repair_quaternions(path: str | Path, field: str, quat: np.ndarray) -> np.ndarray:
    """Unit quaternions: normalise when close to unit (warning beyond rounding), refuse when far."""
    norms = np.linalg.norm(quat, axis=-1)
    deviation = np.abs(norms - 1.0)
    worst = int(np.argmax(deviation))
    if deviation[worst] > QUAT_REPAIR_TOLERANCE:
        raise MotionFormatError(
            path,
            field,
            f"quaternion at frame {worst} has norm {norms[worst]:.4f}; is the column layout right?",
            f"unit quaternions (norm within {QUAT_REPAIR_TOLERANCE} of 1)",
        )
    if deviation[worst] > QUAT_SILENT_TOLERANCE:
        warnings.warn(
            f"{path}: {field}: {int((deviation > QUAT_SILENT_TOLERANCE).sum())} quaternions are not unit "
            f"(worst norm {norms[worst]:.4f} at frame {worst}); normalised",
            MotionWarning,
            stacklevel=3,
        )
    return quat / norms[..., None]


@dataclass(frozen=True)
class LimitReport:
    """Frames and amounts by which joints leave their position limits."""

    frames_outside: dict[str, int]
    worst_excess: dict[str, float]  # rad beyond the limit

    @property
    def any(self) -> bool:
        return bool(self.frames_outside)

    def summary(self) -> str:
        if not self.any:
            return "all joints within limits"
        items = sorted(self.worst_excess.items(), key=lambda kv: -kv[1])
        return "; ".join(f"{j}: {self.frames_outside[j]} frames, up to {e:.3f} rad" for j, e in items)


def joint_limit_report(joint_pos: np.ndarray, tol: float = 1e-6) -> LimitReport:
    """Which joints leave the MJCF limits, in how many frames and by how much."""
    lim = joint_limits()
    below = np.maximum(lim.lower - joint_pos, 0.0)
    above = np.maximum(joint_pos - lim.upper, 0.0)
    excess = np.maximum(below, above)
    outside = excess > tol
    frames = {JOINT_NAMES[j]: int(outside[:, j].sum()) for j in range(len(JOINT_NAMES)) if outside[:, j].any()}
    worst = {j: float(excess[:, JOINT_NAMES.index(j)].max()) for j in frames}
    return LimitReport(frames, worst)


def apply_limit_policy(path: str | Path, joint_pos: np.ndarray, policy: LimitPolicy) -> tuple[np.ndarray, LimitReport]:
    """Report, clamp or refuse joint values outside the limits (reporting is the default everywhere)."""
    report = joint_limit_report(joint_pos)
    if report.any:
        if policy == "error":
            raise MotionFormatError(path, "joint_pos", f"values outside the joint limits: {report.summary()}", "values within the G1's limits")
        if policy == "clamp":
            joint_pos = joint_limits().clamp(joint_pos)
        else:
            warnings.warn(f"{path}: joints outside their limits: {report.summary()}", MotionWarning, stacklevel=3)
    elif policy not in ("report", "clamp", "error"):
        raise ValueError(f"unknown joint-limit policy {policy!r}: use report, clamp or error")
    return joint_pos, report
