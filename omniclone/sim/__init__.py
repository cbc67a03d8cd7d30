"""The MuJoCo C runtime of the G1: simulation with PD at physics rate, sensors, offscreen rendering, video."""

from omniclone.sim.g1sim import G1Sim, G1SimConfig

__all__ = ["G1Sim", "G1SimConfig"]
