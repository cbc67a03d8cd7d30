"""Checks every action chunk passes before anything moves: shape, finite values, ranges, speed.

A chunk that fails is dropped whole (`ChunkError` says why) and the robot keeps the plan in force.
Values a little outside a range (a regression policy's overshoot) are clipped into it; values
further out than the tolerances below mean the policy is broken (wrong normalisation, wrong
action layout) and reject the chunk. Joint speeds between consecutive steps may not exceed the
motors' velocity limits: no real motion the robot could track moves faster.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omniclone.embodiment import head as H
from omniclone.embodiment.g1 import VELOCITY_LIMIT, joint_limits
from omniclone.embodiment.hands import HAND_LOWER, HAND_UPPER
from omniclone.embodiment.timing import POLICY_DT
from omniclone.vla.action_space import BASE_HEIGHT, BASE_VELOCITY, HANDS, HEAD, JOINTS, PLAN_DIM, WAIST_QUAT, ActionSpace

JOINT_TOLERANCE: float = 0.1  # rad beyond a joint's range before the chunk is rejected (within: clipped)
# closure fraction beyond [0, 1]: a few hundred ACT steps regress an open hand to about -0.1, which clipping
# handles; a wrong hand layout (Inspire registers are 0-1000) is far beyond it
HAND_TOLERANCE: float = 0.2
HEAD_TOLERANCE: float = 0.1  # rad beyond the head's range
BASE_HEIGHT_RANGE: tuple[float, float] = (0.3, 1.0)  # m, pelvis height a G1 can take
MAX_BASE_SPEED: float = 3.0  # m/s in any planar direction, rad/s in yaw
# A regressed quaternion is never exactly unit (a few hundred ACT steps give norms ~0.85): within this
# range it is normalised; outside it the layout or normalisation is wrong and the chunk is rejected.
WAIST_QUAT_NORM_RANGE: tuple[float, float] = (0.6, 1.4)


class ChunkError(ValueError):
    """An action chunk that must not reach the robot."""


@dataclass(frozen=True)
class ChunkLimits:
    """Lower / upper bounds of every plan column (NaN: unbounded) and the per-step joint change allowed."""

    lower: np.ndarray  # (PLAN_DIM,)
    upper: np.ndarray
    tolerance: np.ndarray  # (PLAN_DIM,) how far beyond a bound a value may be and still be clipped
    max_joint_step: np.ndarray  # (29,) rad per control period

    @classmethod
    def g1(cls, dt: float = POLICY_DT) -> "ChunkLimits":
        lower = np.full(PLAN_DIM, np.nan)
        upper = np.full(PLAN_DIM, np.nan)
        tol = np.zeros(PLAN_DIM)
        lim = joint_limits()
        lower[JOINTS], upper[JOINTS], tol[JOINTS] = lim.lower, lim.upper, JOINT_TOLERANCE
        lower[HANDS], upper[HANDS], tol[HANDS] = HAND_LOWER, HAND_UPPER, HAND_TOLERANCE
        lower[HEAD], upper[HEAD], tol[HEAD] = H.HEAD_LOWER, H.HEAD_UPPER, HEAD_TOLERANCE
        lower[BASE_HEIGHT], upper[BASE_HEIGHT] = BASE_HEIGHT_RANGE
        lower[BASE_VELOCITY], upper[BASE_VELOCITY] = -MAX_BASE_SPEED, MAX_BASE_SPEED
        return cls(lower, upper, tol, VELOCITY_LIMIT * dt)


def validate_chunk(chunk: object, space: ActionSpace, min_steps: int, limits: ChunkLimits) -> np.ndarray:
    """The chunk as a float (T, space.dim) array, clipped into range; raises `ChunkError` when it is unusable."""
    try:
        a = np.asarray(chunk, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ChunkError(f"action chunk is not numeric: {exc}") from None
    if a.ndim != 2 or a.shape[1] != space.dim:
        raise ChunkError(f"action chunk has shape {a.shape}; expected (steps, {space.dim})")
    if a.shape[0] < min_steps:
        raise ChunkError(f"action chunk has {a.shape[0]} steps; expected at least {min_steps}")
    finite = np.isfinite(a)
    if not finite.all():
        step, col = np.argwhere(~finite)[0]
        raise ChunkError(f"action chunk holds NaN or inf (first at step {step}, {space.names[col]!r})")
    cols = space.columns
    lo, hi, tol = limits.lower[cols], limits.upper[cols], limits.tolerance[cols]
    bounded_lo, bounded_hi = ~np.isnan(lo), ~np.isnan(hi)
    below = bounded_lo & (a < np.where(bounded_lo, lo, 0.0) - tol)
    above = bounded_hi & (a > np.where(bounded_hi, hi, 0.0) + tol)
    if below.any() or above.any():
        step, col = np.argwhere(below | above)[0]
        raise ChunkError(
            f"action chunk step {step}: {space.names[col]} = {a[step, col]:.4g} is outside "
            f"[{lo[col]:.4g}, {hi[col]:.4g}] by more than {tol[col]:g}"
        )
    a = np.clip(a, np.where(bounded_lo, lo, -np.inf), np.where(bounded_hi, hi, np.inf))
    if space.has_waist_quat:
        q = a[:, [np.flatnonzero(cols == c)[0] for c in range(WAIST_QUAT.start, WAIST_QUAT.stop)]]
        norm = np.linalg.norm(q, axis=1)
        low, high = WAIST_QUAT_NORM_RANGE
        bad = (norm < low) | (norm > high)
        if bad.any():
            raise ChunkError(
                f"action chunk step {int(np.argmax(bad))}: waist quaternion has norm {norm[bad][0]:.3f}; "
                f"expected a unit quaternion (norms in [{low}, {high}] are normalised)"
            )
        quat_cols = [np.flatnonzero(cols == c)[0] for c in range(WAIST_QUAT.start, WAIST_QUAT.stop)]
        a[:, quat_cols] = q / norm[:, None]
    joint_cols = np.flatnonzero(cols < JOINTS.stop)
    if len(joint_cols) and a.shape[0] > 1:
        step_size = np.abs(np.diff(a[:, joint_cols], axis=0))
        allowed = limits.max_joint_step[cols[joint_cols]]
        fast = step_size > allowed
        if fast.any():
            step, j = np.argwhere(fast)[0]
            name = space.names[joint_cols[j]]
            raise ChunkError(
                f"action chunk steps {step}->{step + 1}: {name} moves {step_size[step, j]:.3f} rad in one "
                f"control period; the motor's limit is {allowed[j]:.3f}"
            )
    return a
