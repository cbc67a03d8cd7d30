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
    """Clamp PD targets into the joint range and the head and hand ranges; optionally to what the motor torque can reach.

    Torque (`clamp_torque=True`): a position target q* commands the PD torque kp (q* - q) - kd qdot of the
    controller's actuation model (its gains and limits, which the robot's PD runs), so q* is held within
    q + kd qdot / kp +- torque_limit / kp: at the start of the control period the PD never asks for more
    than that model's limit. It is off by default: the motors saturate their torque themselves (MuJoCo's
    actuator force range in simulation, the motor drivers on the G1), and a clamp taken at the start of a
    20 ms period also takes away torque the motor would deliver later in it, as the joint moves.
    Measured on the default tracker following a held-out LAFAN1 walk in simulation: 60 s without a fall
    unclamped, a fall at 37 s with the window centred on q and at 34 s with it centred for the damping
    term; the clamps that mattered were ankle-pitch balance corrections.
    """

    def __init__(self, margin: float = 0.0, actuation: ActuationModel = MJLAB_ACTUATION, clamp_torque: bool = False) -> None:
        lim = joint_limits()
        span = lim.upper - lim.lower
        self.lower = lim.lower + margin * span
        self.upper = lim.upper - margin * span
        self.clamp_torque = clamp_torque
        self.torque_span = actuation.torque_limit / actuation.kp
        kp = np.asarray(actuation.kp, dtype=np.float64)
        # kd / kp: where the damping term moves the window's centre (0 for a joint without stiffness)
        self.damping_ratio = np.divide(actuation.kd, kp, out=np.zeros_like(kp), where=kp > 0)

    def apply(self, targets: Targets, joint_pos: np.ndarray, joint_vel: np.ndarray | None = None) -> tuple[Targets, LimitReport]:
        report = LimitReport()
        q = np.clip(targets.joints, self.lower, self.upper)
        report.joint_range = int(np.count_nonzero(q != targets.joints))
        q_torque = q
        if self.clamp_torque:
            centre = joint_pos if joint_vel is None else joint_pos + self.damping_ratio * joint_vel
            q_torque = np.clip(q, centre - self.torque_span, centre + self.torque_span)
            report.torque = int(np.count_nonzero(q_torque != q))
        head = np.clip(targets.head, H.HEAD_LOWER, H.HEAD_UPPER)
        report.head = int(np.count_nonzero(head != targets.head))
        hands = np.clip(targets.hands, HAND_LOWER, HAND_UPPER)
        report.hands = int(np.count_nonzero(hands != targets.hands))
        return Targets(q_torque, head, hands), report
