"""MjSpec building blocks shared by the scene builders (robot joints, head, hands)."""

from __future__ import annotations

import mujoco
import numpy as np


def add_position_actuator(spec: mujoco.MjSpec, name: str, joint: str, kp: float, kd: float, effort: float) -> mujoco.MjsActuator:
    """A MuJoCo <position> actuator: tau = clip(kp (ctrl - q) - kd qdot, +-effort), at every physics step."""
    act = spec.add_actuator(name=name, target=joint)
    act.trntype = mujoco.mjtTrn.mjTRN_JOINT
    act.dyntype = mujoco.mjtDyn.mjDYN_NONE
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    act.gainprm[0] = kp
    act.biasprm[1] = -kp
    act.biasprm[2] = -kd
    act.inheritrange = 0.0
    act.ctrllimited = False  # setpoints beyond the joint range are allowed; the force is clipped
    act.forcelimited = True
    act.forcerange[:] = np.array([-effort, effort])
    return act
