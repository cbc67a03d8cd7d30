"""The MuJoCo C runtime of the G1: simulation with PD at physics rate, sensors, offscreen rendering, video."""

from omniclone.sim.g1sim import G1Sim, G1SimConfig
from omniclone.sim.task_success import TaskOutcome, task_outcome

__all__ = ["G1Sim", "G1SimConfig", "TaskOutcome", "task_outcome"]
