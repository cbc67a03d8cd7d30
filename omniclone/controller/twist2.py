"""TWIST2's general motion tracker (MIT, (c) 2025 Yanjie Ze) as a batched policy and a `Controller`.

Observation (1432) = cur (127) | 10 previous cur vectors, oldest first, zero at the start (1270) |
mimic (35). cur = mimic (35) + proprio (92).
mimic: reference root linear velocity x, y in the reference root frame, root height, roll, pitch,
yaw rate in the root frame, 29 joint angles (SDK order).
proprio: robot body-frame angular velocity x 0.25, roll, pitch, q - default, qdot x 0.05 with the
ankle joints zeroed, the last raw action.
Action: clip +-10, q* = default + 0.5 a, with TWIST2's own default pose, PD gains and torque
limits (the kp numbers): `TWIST2_ACTUATION`. TWIST2 was trained at 1 kHz; with its kd integrated
implicitly at 200 Hz (MuJoCo position actuators under implicitfast) it stands and tracks as at
1 kHz (LAFAN1 walk joint error 0.077 rad against 0.078) and simulates ~7x faster.

`drift_correction` (a gain in 1/s, 0 = off) is OmniClone's addition: TWIST2 sees the reference
only as velocities, so it drifts from where the reference is. With a gain it is shown the
reference root velocity plus gain x the horizontal offset from the robot to the reference root,
in the robot's heading frame, and the yaw rate plus gain x the heading error: it steers back onto
the reference's path. The distilled student learns that behaviour from its drift token.

`speed` (1 = off) is another: the reference's root velocity is shown scaled by it, a feed-forward
against TWIST2's lag behind fast walks (it walks slower than it is told). Measured on OmniBench seed 2
(validation) with drift correction 3/s: 187 of 360 clips at speed 1, 196 at 1.3 (walks 17 -> 23 of 60).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from omniclone import rotations as rot
from omniclone.controller.base import TrackerAction
from omniclone.embodiment.actuation import ActuationModel
from omniclone.embodiment.g1 import NUM_JOINTS, joint_indices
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
NATIVE_PHYSICS_DT = 0.001  # TWIST2's training rate (20 substeps per 50 Hz step)
STAND_ROOT_HEIGHT = 0.779  # pelvis height with the feet on the floor at TWIST2's default pose
DRIFT_SPEED_LIMIT = 0.6  # m/s: most the drift correction adds to the commanded velocity
DRIFT_YAW_RATE_LIMIT = 1.0  # rad/s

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

TWIST2_ACTUATION = ActuationModel(
    "twist2", TWIST2_KP, TWIST2_KD, TWIST2_DEFAULT_JOINT_POS, np.full(NUM_JOINTS, ACTION_SCALE), TWIST2_TORQUE_LIMIT,
    physics_dt=0.005, decimation=4, damping="implicit", action_clip=ACTION_CLIP,
)


def mimic_observation(root_pos, root_quat, root_lin_vel, root_ang_vel, joint_pos) -> np.ndarray:
    """(B, 35): the reference values TWIST2 tracks, from world-frame reference root states (B, …)."""
    q = rot.quat_normalize(np.asarray(root_quat, dtype=np.float64))
    lin = rot.quat_apply_inverse(q, root_lin_vel)
    ang = rot.quat_apply_inverse(q, root_ang_vel)
    roll, pitch, _ = rot.quat_to_euler_xyz(q)
    return np.concatenate([lin[:, :2], root_pos[:, 2:3], roll[:, None], pitch[:, None], ang[:, 2:3], joint_pos], axis=-1)


def drift_corrected_mimic(mimic: np.ndarray, ref_root_pos, ref_root_quat, ref_root_lin_vel, robot_root_pos, robot_root_quat, gain: float) -> np.ndarray:
    """The mimic vectors (B, 35) with velocity and yaw rate steering the robot back onto the reference root (see module doc)."""
    out = mimic.copy()
    offset = np.asarray(ref_root_pos, dtype=np.float64) - robot_root_pos
    offset[:, 2] = 0.0
    correction = gain * offset
    speed = np.linalg.norm(correction, axis=-1, keepdims=True)
    correction *= np.minimum(1.0, DRIFT_SPEED_LIMIT / np.maximum(speed, 1e-9))
    robot_heading = rot.quat_yaw_only(rot.quat_normalize(robot_root_quat))
    out[:, :2] = rot.quat_apply_inverse(robot_heading, ref_root_lin_vel + correction)[:, :2]
    yaw_error = rot.quat_yaw(rot.quat_normalize(ref_root_quat)) - rot.quat_yaw(robot_heading)
    yaw_error = (yaw_error + np.pi) % (2 * np.pi) - np.pi
    out[:, 5] += np.clip(gain * yaw_error, -DRIFT_YAW_RATE_LIMIT, DRIFT_YAW_RATE_LIMIT)
    return out


def reference_mimic(ref_root_pos, ref_root_quat, ref_root_lin_vel, ref_root_ang_vel, ref_joint_pos, robot_root_pos, robot_root_quat,
                    drift: float = 0.0, speed: float = 1.0) -> np.ndarray:
    """(B, 35) what TWIST2 is shown of the reference: its velocity scaled by `speed`, drift-corrected when `drift` > 0."""
    lin = np.asarray(ref_root_lin_vel, dtype=np.float64) * speed
    mimic = mimic_observation(ref_root_pos, ref_root_quat, lin, ref_root_ang_vel, ref_joint_pos)
    if drift > 0:
        mimic = drift_corrected_mimic(mimic, ref_root_pos, ref_root_quat, lin, robot_root_pos, robot_root_quat, drift)
    return mimic


def proprio_observation(root_quat, root_ang_vel_b, joint_pos, joint_vel, last_action) -> np.ndarray:
    """(B, 92): TWIST2's proprioception from robot states (body-frame angular velocity, SDK-order joints)."""
    q = rot.quat_normalize(np.asarray(root_quat, dtype=np.float64))
    roll, pitch, _ = rot.quat_to_euler_xyz(q)
    qdot = np.asarray(joint_vel, dtype=np.float64) * JOINT_VEL_SCALE
    qdot[:, _ANKLES] = 0.0
    return np.concatenate([root_ang_vel_b * ANG_VEL_SCALE, roll[:, None], pitch[:, None], joint_pos - TWIST2_DEFAULT_JOINT_POS, qdot, last_action], axis=-1)


class Twist2Policy:
    """TWIST2 on a batch of B robots: keeps each one's observation history and last action."""

    actuation = TWIST2_ACTUATION

    def __init__(self, path: str | Path, batch: int = 1, threads: int = 1) -> None:
        import onnxruntime as ort

        from omniclone.controller.onnx_policy import policy_session_options

        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"{self.path}: no such ONNX file (TWIST2's twist2_1017_20k.onnx)")
        try:
            self.session = ort.InferenceSession(str(self.path), policy_session_options(threads), providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own exception types for corrupt graphs
            raise ValueError(f"{self.path}: not a loadable ONNX graph ({exc})") from exc
        inputs = self.session.get_inputs()
        if len(inputs) != 1 or inputs[0].shape[-1] != OBS_SIZE:
            raise ValueError(f"{self.path}: expected one input of {OBS_SIZE} values (TWIST2), got {[(i.name, i.shape) for i in inputs]}")
        self._input = inputs[0].name
        self.batch = int(batch)
        self.history = np.zeros((self.batch, HISTORY, CUR_SIZE))
        self.last_action = np.zeros((self.batch, NUM_JOINTS))

    def reset(self, envs: np.ndarray | slice = slice(None)) -> None:
        self.history[envs] = 0.0
        self.last_action[envs] = 0.0

    def observation(self, mimic: np.ndarray, root_quat, root_ang_vel_b, joint_pos, joint_vel) -> np.ndarray:
        """(B, 1432) for this step; shifts the history (call once per control step)."""
        cur = np.concatenate([mimic, proprio_observation(root_quat, root_ang_vel_b, joint_pos, joint_vel, self.last_action)], axis=-1)
        obs = np.concatenate([cur, self.history.reshape(self.batch, -1), mimic], axis=-1)
        self.history[:, :-1] = self.history[:, 1:]
        self.history[:, -1] = cur
        return obs

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Raw actions (B, 29), clipped to +-ACTION_CLIP; remembered as the last action."""
        raw = self.session.run(None, {self._input: obs.astype(np.float32)})[0].astype(np.float64)
        self.last_action = np.clip(raw, -ACTION_CLIP, ACTION_CLIP)
        return self.last_action.copy()


def _frame_arrays(frame: ReferenceFrame) -> tuple[np.ndarray, ...]:
    return tuple(np.asarray(v, dtype=np.float64)[None] for v in (frame.root_pos, frame.root_quat, frame.root_lin_vel, frame.root_ang_vel, frame.joint_pos))


class Twist2Controller:
    """TWIST2 in our 50 Hz loops (`Controller`), in its own actuation model.

    `lookahead` picks which reference frame it is shown: 1 (default) = the frame the robot should
    reach at the end of this 20 ms step, 0 = the frame of now. `drift_correction` (1/s, 0 = off) and
    `speed` (1 = off): see the module doc.
    """

    horizon = 1
    actuation = TWIST2_ACTUATION

    def __init__(self, path: str | Path, lookahead: int = 1, drift_correction: float = 0.0, speed: float = 1.0) -> None:
        if speed <= 0:
            raise ValueError(f"twist2 controller: speed must be > 0, got {speed}")
        self.policy = Twist2Policy(path)
        self.path = self.policy.path
        self.lookahead = int(lookahead)
        self.drift_correction = float(drift_correction)
        self.speed = float(speed)
        self.default = TWIST2_DEFAULT_JOINT_POS

    def reset(self, state: RobotState, reference: list[ReferenceFrame]) -> None:
        self.policy.reset()

    def observation(self, state: RobotState, reference: list[ReferenceFrame]) -> np.ndarray:
        frame = reference[min(self.lookahead, len(reference) - 1)]
        mimic = reference_mimic(*_frame_arrays(frame), state.root_pos[None], state.root_quat[None], self.drift_correction, self.speed)
        gyro_b = rot.quat_apply_inverse(rot.quat_normalize(state.root_quat), state.root_ang_vel)[None]
        return self.policy.observation(mimic, state.root_quat[None], gyro_b, state.joint_pos[None], state.joint_vel[None])[0]

    def proprio_observation(self, state: RobotState) -> np.ndarray:
        gyro_b = rot.quat_apply_inverse(rot.quat_normalize(state.root_quat), state.root_ang_vel)[None]
        return proprio_observation(state.root_quat[None], gyro_b, state.joint_pos[None], state.joint_vel[None], self.policy.last_action)[0]

    @property
    def _history(self) -> np.ndarray:
        return self.policy.history[0]

    def act(self, state: RobotState, reference: list[ReferenceFrame]) -> TrackerAction:
        action = self.policy.act(self.observation(state, reference)[None])[0]
        return TrackerAction(self.actuation.targets(action), raw_action=action)
