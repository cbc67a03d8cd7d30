"""Limits every PD target passes before it reaches a motor: joint range, torque, head and hand ranges."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omniclone.embodiment import head as H
from omniclone.embodiment.actuation import MJLAB_ACTUATION, ActuationModel
from omniclone.embodiment.g1 import joint_limits
from omniclone.embodiment.hands import HAND_LOWER, HAND_UPPER


@dataclass
class Targets:
    """PD position targets for one control period: body joints, head, hands."""

    joints: np.ndarray  # (29,)
    head: np.ndarray  # (2,)
    hands: np.ndarray  # (12,)


@dataclass
class LimitReport:
    """How many targets one `TargetLimits.apply` changed, by cause."""

    joint_range: int = 0
    torque: int = 0
    head: int = 0
    hands: int = 0

    @property
    def any(self) -> bool:
        return bool(self.joint_range or self.torque or self.head or self.hands)


class TargetLimits:
    """Clamp PD targets into the joint range, then to what the motor torque can reach.

    Torque: a position target q* commands kp (q* - q) at standstill, so q* is held within
    q +- torque_limit / kp of the controller's actuation model (its gains and limits, which the robot's
    PD runs) — the PD torque never asks for more than that model's torque limit.
    """

    def __init__(self, margin: float = 0.0, actuation: ActuationModel = MJLAB_ACTUATION) -> None:
        lim = joint_limits()
        span = lim.upper - lim.lower
        self.lower = lim.lower + margin * span
        self.upper = lim.upper - margin * span
        self.torque_span = actuation.torque_limit / actuation.kp

    def apply(self, targets: Targets, joint_pos: np.ndarray) -> tuple[Targets, LimitReport]:
        report = LimitReport()
        q = np.clip(targets.joints, self.lower, self.upper)
        report.joint_range = int(np.count_nonzero(q != targets.joints))
        lo = joint_pos - self.torque_span
        hi = joint_pos + self.torque_span
        q_torque = np.clip(q, lo, hi)
        report.torque = int(np.count_nonzero(q_torque != q))
        head = np.clip(targets.head, H.HEAD_LOWER, H.HEAD_UPPER)
        report.head = int(np.count_nonzero(head != targets.head))
        hands = np.clip(targets.hands, HAND_LOWER, HAND_UPPER)
        report.hands = int(np.count_nonzero(hands != targets.hands))
        return Targets(q_torque, head, hands), report
