"""The robot a teleoperation server drives: state out, PD targets in, once per control period."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from omniclone.embodiment.actuation import MJLAB_ACTUATION, ActuationModel
from omniclone.embodiment.state import RobotState
from omniclone.motion.frame import ReferenceFrame
from omniclone.sim.g1sim import G1Sim, G1SimConfig

ROBOTS: tuple[str, ...] = ("sim",)


class TeleopRobot(Protocol):
    def state(self) -> RobotState: ...

    def command(self, joint_targets: np.ndarray, head_targets: np.ndarray | None = None) -> None:
        """Hand PD targets to the robot for the coming control period."""
        ...

    def close(self) -> None: ...


class SimRobot:
    """The simulated G1 (MuJoCo) advanced one control period per command, in step with the loop."""

    def __init__(self, sim: G1Sim | None = None, *, start: ReferenceFrame | None = None) -> None:
        self.sim = sim if sim is not None else G1Sim(G1SimConfig())
        self.sim.reset(start)

    def state(self) -> RobotState:
        return self.sim.state()

    def command(self, joint_targets: np.ndarray, head_targets: np.ndarray | None = None) -> None:
        self.sim.step(joint_targets, head_targets)

    def close(self) -> None:
        self.sim.close()


def make_robot(kind: str, actuation: ActuationModel = MJLAB_ACTUATION) -> TeleopRobot:
    """The robot `teleop serve` drives, its PD set up for the controller's actuation model."""
    if kind == "sim":
        return SimRobot(G1Sim(G1SimConfig(actuation=actuation)))
    raise ValueError(f"robot {kind!r}: expected one of {ROBOTS}")
