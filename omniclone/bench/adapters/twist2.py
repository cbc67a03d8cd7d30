"""TWIST2 for OmniBench: the controller and its actuation live in `omniclone.controller.twist2`.

`twist2_model` builds TWIST2's native scene (1 kHz physics, its gains and torque limits) for the
sim2sim check that its 200 Hz implicit-damping actuation model behaves as at 1 kHz.
"""

from __future__ import annotations

import mujoco

from omniclone.controller.twist2 import (  # noqa: F401  (re-exported for the bench and its tests)
    ACTION_CLIP,
    ACTION_SCALE,
    CUR_SIZE,
    HISTORY,
    MIMIC_SIZE,
    NATIVE_PHYSICS_DT,
    OBS_SIZE,
    PROPRIO_SIZE,
    STAND_ROOT_HEIGHT,
    TWIST2_ACTUATION,
    TWIST2_DEFAULT_JOINT_POS,
    TWIST2_KD,
    TWIST2_KP,
    TWIST2_TORQUE_LIMIT,
    Twist2Controller,
)
from omniclone.embodiment.actuation import configure_model
from omniclone.embodiment.scene import SceneOptions, build_g1_model

PHYSICS_DT = NATIVE_PHYSICS_DT
DECIMATION = 20  # 50 Hz policy at TWIST2's native 1 kHz


def twist2_model(with_head: bool = False) -> mujoco.MjModel:
    """The G1 scene with TWIST2's gains, torque limits and its native 1 kHz physics (decimation `DECIMATION`)."""
    from dataclasses import replace

    model = build_g1_model(SceneOptions(with_head=with_head, with_floor_texture=False))
    return configure_model(model, replace(TWIST2_ACTUATION, physics_dt=PHYSICS_DT, decimation=DECIMATION))
