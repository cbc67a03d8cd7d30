"""TWIST2's general motion tracker (ONNX) as a `Controller`, with the simulation it expects.

Observation (1432) = cur (127) | 10 previous cur vectors, oldest first, zero at the start (1270) |
mimic (35). cur = mimic (35) + proprio (92).
mimic: reference root linear velocity x, y in the reference root frame, root height, roll, pitch,
yaw rate in the root frame, 29 joint angles (SDK order).
proprio: robot body-frame angular velocity x 0.25, roll, pitch, q - default, qdot x 0.05 with the
ankle joints zeroed, the last raw action.
Action: clip +-10, q* = default + 0.5 a. TWIST2 has its own default pose, PD gains and torque
limits (the kp numbers) and runs physics at 1 kHz with 20 substeps per 50 Hz step; `twist2_model`
builds that scene from the same G1 MJCF (`build_g1_spec`) so only what TWIST2 needs changes.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from omniclone import rotations as rot
from omniclone.bench.adapters.onnx_session import cpu_session, require_io
from omniclone.controller.base import TrackerAction
from omniclone.embodiment.g1 import JOINT_NAMES, NUM_JOINTS, joint_indices
from omniclone.embodiment.scene import SceneOptions, build_g1_spec
from omniclone.embodiment.state import RobotState
from omniclone.motion.frame import ReferenceFrame

MIMIC_SIZE = 35
PROPRIO_SIZE = 92
CUR_SIZE = MIMIC_SIZE + PROPRIO_SIZE
HISTORY = 10
OBS_SIZE = CUR_SIZE * (HISTORY + 1) + MIMIC_SIZE  # 1432
ANG_VEL_SCALE = 0.25
JOINT_VEL_SCALE = 0.05
ACTION_CLIP = 10.0
ACTION_SCALE = 0.5
PHYSICS_DT = 0.001
DECIMATION = 20  # 50 Hz policy
STAND_ROOT_HEIGHT = 0.779  # pelvis height with the feet on the floor at TWIST2's default pose

_ANKLES = joint_indices(("left_ankle_pitch_joint", "left_ankle_roll_joint", "right_ankle_pitch_joint", "right_ankle_roll_joint"))

# Per-limb tables of TWIST2's deployment: leg (hip pitch, roll, yaw, knee, ankle pitch, roll), waist, arm (7).
_LEG_DEFAULT = (-0.2, 0.0, 0.0, 0.4, -0.2, 0.0)
_ARM_DEFAULT_LEFT = (0.0, 0.4, 0.0, 1.2, 0.0, 0.0, 0.0)
_ARM_DEFAULT_RIGHT = (0.0, -0.4, 0.0, 1.2, 0.0, 0.0, 0.0)
_LEG_KP, _WAIST_KP, _ARM_KP = (100, 100, 100, 150, 40, 40), 150, (40, 40, 40, 40, 4, 4, 4)
_LEG_KD, _WAIST_KD, _ARM_KD = (2, 2, 2, 4, 2, 2), 4, (5, 5, 5, 5, 0.2, 0.2, 0.2)


def _sdk_order(leg, waist, arm_left, arm_right) -> np.ndarray:
    values = np.array([*leg, *leg, waist, waist, waist, *arm_left, *arm_right], dtype=np.float64)
    assert len(values) == NUM_JOINTS
    values.setflags(write=False)
    return values


TWIST2_DEFAULT_JOINT_POS = _sdk_order(_LEG_DEFAULT, 0.0, _ARM_DEFAULT_LEFT, _ARM_DEFAULT_RIGHT)
TWIST2_KP = _sdk_order(_LEG_KP, _WAIST_KP, _ARM_KP, _ARM_KP)
TWIST2_KD = _sdk_order(_LEG_KD, _WAIST_KD, _ARM_KD, _ARM_KD)
TWIST2_TORQUE_LIMIT = TWIST2_KP  # TWIST2 clips torques to the kp numbers (N m)


def twist2_model(with_head: bool = False) -> mujoco.MjModel:
    """The G1 scene with TWIST2's gains, torque limits and 1 kHz physics (decimation `DECIMATION`)."""
    spec = build_g1_spec(SceneOptions(with_head=with_head, with_floor_texture=False))
    spec.option.timestep = PHYSICS_DT
    for i, name in enumerate(JOINT_NAMES):
        act = spec.actuator(name)
        act.gainprm[0] = TWIST2_KP[i]
        act.biasprm[1] = -TWIST2_KP[i]
        act.biasprm[2] = -TWIST2_KD[i]
        act.forcerange[:] = np.array([-TWIST2_TORQUE_LIMIT[i], TWIST2_TORQUE_LIMIT[i]])
    return spec.compile()


def mimic_observation(frame: ReferenceFrame) -> np.ndarray:
    """The 35 reference values TWIST2 tracks."""
    q = rot.quat_normalize(np.asarray(frame.root_quat, dtype=np.float64))
    lin = rot.quat_apply_inverse(q, frame.root_lin_vel)
    ang = rot.quat_apply_inverse(q, frame.root_ang_vel)
    roll, pitch, _ = rot.quat_to_euler_xyz(q)
    return np.concatenate([lin[:2], [frame.root_pos[2], roll, pitch, ang[2]], frame.joint_pos])


class Twist2Controller:
    """TWIST2 in our loop: builds its observation from `RobotState` and the reference window.

    `lookahead` picks which reference frame it is shown: 1 (default) = the frame the robot should
    reach at the end of this 20 ms step, 0 = the frame of now.
    """

    horizon = 1

    def __init__(self, path: str | Path, lookahead: int = 1) -> None:
        self.path = Path(path)
        self.session = cpu_session(self.path)
        require_io(self.session, self.path, {self.session.get_inputs()[0].name: OBS_SIZE}, ())
        self._input = self.session.get_inputs()[0].name
        self.lookahead = int(lookahead)
        self.default = TWIST2_DEFAULT_JOINT_POS
        self._history = np.zeros((HISTORY, CUR_SIZE))
        self._last_action = np.zeros(NUM_JOINTS)

    def reset(self, state: RobotState, reference: list[ReferenceFrame]) -> None:
        self._history[:] = 0.0
        self._last_action = np.zeros(NUM_JOINTS)

    def proprio_observation(self, state: RobotState) -> np.ndarray:
        q = rot.quat_normalize(state.root_quat)
        ang = rot.quat_apply_inverse(q, state.root_ang_vel) * ANG_VEL_SCALE
        roll, pitch, _ = rot.quat_to_euler_xyz(q)
        qdot = state.joint_vel * JOINT_VEL_SCALE
        qdot[_ANKLES] = 0.0
        return np.concatenate([ang, [roll, pitch], state.joint_pos - self.default, qdot, self._last_action])

    def observation(self, state: RobotState, reference: list[ReferenceFrame]) -> np.ndarray:
        frame = reference[min(self.lookahead, len(reference) - 1)]
        mimic = mimic_observation(frame)
        cur = np.concatenate([mimic, self.proprio_observation(state)])
        obs = np.concatenate([cur, self._history.reshape(-1), mimic])
        self._history = np.roll(self._history, -1, axis=0)
        self._history[-1] = cur
        return obs

    def act(self, state: RobotState, reference: list[ReferenceFrame]) -> TrackerAction:
        obs = self.observation(state, reference)
        raw = self.session.run(None, {self._input: obs.astype(np.float32)[None]})[0][0].astype(np.float64)
        action = np.clip(raw, -ACTION_CLIP, ACTION_CLIP)
        self._last_action = action
        return TrackerAction(self.default + ACTION_SCALE * action, raw_action=action)
