"""`ReferenceFrame`: one instant of a reference motion, what every reference source produces."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ReferenceFrame:
    """Root pose, joint positions, velocities and (optionally) body poses of the reference at one instant.

    World frame, z up; quaternions w x y z; `root_ang_vel` and body angular velocities in the
    world frame; body arrays follow `omniclone.embodiment.BODY_NAMES`.
    """

    time: float
    root_pos: np.ndarray  # (3,)
    root_quat: np.ndarray  # (4,)
    joint_pos: np.ndarray  # (29,)
    joint_vel: np.ndarray  # (29,)
    root_lin_vel: np.ndarray  # (3,)
    root_ang_vel: np.ndarray  # (3,)
    body_pos: np.ndarray | None = None  # (30, 3)
    body_quat: np.ndarray | None = None  # (30, 4)
    body_lin_vel: np.ndarray | None = None  # (30, 3)
    body_ang_vel: np.ndarray | None = None  # (30, 3)
    head_pos: np.ndarray | None = None  # (2,) head yaw, pitch command
    hand_pos: np.ndarray | None = None  # (12,) hand joint command

    def is_finite(self) -> bool:
        """True when every array present holds finite numbers."""
        arrays = [v for v in vars(self).values() if isinstance(v, np.ndarray)]
        return all(bool(np.all(np.isfinite(a))) for a in arrays)
