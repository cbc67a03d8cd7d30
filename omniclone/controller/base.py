"""The controller interface every reference source drives: robot state + reference window -> PD targets.

The 50 Hz loops (teleop server, LeRobot robot, VLA bridge, OmniBench runner) talk to any
`Controller` — the transformer tracker, or the baselines below — through this one interface.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, NUM_JOINTS
from omniclone.embodiment.state import RobotState
from omniclone.motion.frame import ReferenceFrame


@dataclass
class TrackerAction:
    """What a controller commands for one 50 Hz period."""

    joint_targets: np.ndarray  # (29,) PD position targets, SDK order
    raw_action: np.ndarray | None = None  # the policy's output before scaling (for the next observation)
    head_targets: np.ndarray | None = None  # (2,) head yaw, pitch
    hand_targets: np.ndarray | None = None  # (12,) hand joints

    def __post_init__(self) -> None:
        self.joint_targets = np.asarray(self.joint_targets, dtype=np.float64)
        if self.joint_targets.shape != (NUM_JOINTS,):
            raise ValueError(f"TrackerAction.joint_targets: expected shape ({NUM_JOINTS},), got {self.joint_targets.shape}")
        if not np.all(np.isfinite(self.joint_targets)):
            raise ValueError("TrackerAction.joint_targets holds NaN or inf")


@runtime_checkable
class Controller(Protocol):
    """A low-level whole-body controller running at the policy rate.

    `reference` is the reference window: reference[0] is the frame to track now, reference[k] the
    frame k policy steps (20 ms each) ahead, for k up to `horizon`. Sources that cannot see the
    future (a live operator) repeat their latest frame.
    """

    horizon: int  # future frames needed beyond the current one

    def reset(self, state: RobotState, reference: list[ReferenceFrame]) -> None: ...

    def act(self, state: RobotState, reference: list[ReferenceFrame]) -> TrackerAction: ...


class HoldController:
    """PD to the default pose whatever the reference says: what doing nothing scores."""

    horizon = 0

    def reset(self, state: RobotState, reference: list[ReferenceFrame]) -> None:
        pass

    def act(self, state: RobotState, reference: list[ReferenceFrame]) -> TrackerAction:
        return TrackerAction(DEFAULT_JOINT_POS.copy())


class JointReplayController:
    """The reference's joint angles as PD targets (open loop in joint space, no balance)."""

    horizon = 0

    def reset(self, state: RobotState, reference: list[ReferenceFrame]) -> None:
        pass

    def act(self, state: RobotState, reference: list[ReferenceFrame]) -> TrackerAction:
        frame = reference[0]
        return TrackerAction(frame.joint_pos.copy(), head_targets=frame.head_pos, hand_targets=frame.hand_pos)
