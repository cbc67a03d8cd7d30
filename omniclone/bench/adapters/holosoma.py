"""holosoma's whole-body-tracking policy (FastSAC, G1 29-DoF) as a `Controller`, run in our simulation.

The graph embeds its own motion (a 6774-frame dance at 50 Hz) and returns the reference at each
`time_step` beside the action, so it ignores the reference it is handed: what it checks is our
simulation. Its gains are mjlab's (kp = armature (2 pi 10 Hz)^2, verified against the graph's
metadata on load), its default angles are mjlab's G1 default and it runs PD at 200 Hz with
decimation 4 — G1Sim's defaults.

It was trained in Isaac Sim, not mjlab: holosoma computes the PD torque from the state at the
start of each 5 ms physics step and applies it as a constant torque (explicit PD), on a floor of
friction 1.0 (the robot's friction randomised around it). `holosoma_model()` is G1Sim's scene under
those two conventions; the dance is run there, as TWIST2 runs in its own scene. In mjlab's own scene
(implicit damping of the position actuators, foot friction 0.6) the policy falls at the aerial spin
near 29.3 s in about half of the starts; `benchmarks/holosoma_reference.py` measures both, beside an
independent plain-MuJoCo harness of the shared-data README's check.

Observation (154), in this order: previous raw action (29), pelvis gyro in the body frame (3),
q - default (29), qdot (29), reference joint_pos (29) and joint_vel (29) from the graph at the
current time step, then the torso orientation error: q_rel = conj(q_torso) q_torso_ref, each
with its yaw removed (the robot's at the start, the reference's at frame 0), as the first two
columns of mat(q_rel) [R00, R01, R10, R11, R20, R21]. Action: q* = default + action.
"""

from __future__ import annotations

from dataclasses import dataclass
import re
from pathlib import Path

import mujoco
import numpy as np

from omniclone import rotations as rot
from omniclone.bench.adapters.onnx_session import cpu_session, onnx_metadata, require_io
from omniclone.bench.errors import PolicySpecError
from omniclone.controller.base import TrackerAction
from omniclone.embodiment.bodies import ANCHOR_INDEX, FOOT_GEOM_PATTERN
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, JOINT_NAMES, KD, KP, NUM_JOINTS
from omniclone.embodiment.scene import SceneOptions, build_g1_spec
from omniclone.embodiment.state import RobotState
from omniclone.motion.frame import ReferenceFrame

OBS_SIZE = 154
DANCE_FRAMES = 6774  # frames of the embedded motion (50 Hz)
START_ROOT_HEIGHT = 0.76  # holosoma starts the robot standing at this pelvis height
# The last 100 frames blend synthetically back to frame 0 (the root slides ~4 m): not part of the dance.
SYNTHETIC_TAIL_FRAMES = 100
GAIN_TOLERANCE = 1e-4  # relative: the graph's kp/kd must be mjlab's
# holosoma's training floor (static = dynamic friction 1.0, "multiply" combine) and MuJoCo's default.
HOLOSOMA_FOOT_FRICTION = 1.0


def holosoma_model(with_head: bool = False) -> mujoco.MjModel:
    """G1Sim's scene under holosoma's training conventions: explicit PD at 200 Hz and foot friction 1.0.

    With the Euler integrator MuJoCo evaluates the position actuators' kp (q* - q) - kd qdot at the
    start of each step and holds it for the step (the G1 has no joint damping for Euler to treat
    implicitly), which is holosoma's torque loop; mjlab's implicitfast instead integrates the kd term
    implicitly. Everything else (bodies, armature, gains, effort limits, contacts, solver) is mjlab's.
    """
    spec = build_g1_spec(SceneOptions(with_head=with_head, with_floor_texture=False))
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    for geom in spec.geoms:
        if re.match(FOOT_GEOM_PATTERN, geom.name or ""):
            geom.friction[0] = HOLOSOMA_FOOT_FRICTION
    return spec.compile()


@dataclass(frozen=True)
class HolosomaReference:
    """What the graph says the robot should do at one time step."""

    joint_pos: np.ndarray  # (29,)
    joint_vel: np.ndarray  # (29,)
    torso_pos: np.ndarray  # (3,) world, as the graph's training scene placed it
    torso_quat: np.ndarray  # (4,) wxyz


class HolosomaController:
    """holosoma's dance tracker: steps through its embedded motion, one graph time step per control step."""

    horizon = 0

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.session = cpu_session(self.path)
        require_io(self.session, self.path, {"obs": OBS_SIZE, "time_step": 1}, ("actions", "joint_pos", "joint_vel", "ref_pos_xyz", "ref_quat_xyzw"))
        meta = onnx_metadata(self.session)
        self._check_metadata(meta)
        self.default = DEFAULT_JOINT_POS.copy()
        self._step = 0
        self._last_action = np.zeros(NUM_JOINTS)
        self._yaw_robot0 = np.array([1.0, 0, 0, 0])
        self._yaw_ref0 = np.array([1.0, 0, 0, 0])

    def _check_metadata(self, meta: dict) -> None:
        names = meta.get("dof_names")
        if names is not None and list(names) != list(JOINT_NAMES):
            raise PolicySpecError(f"{self.path}: dof_names differ from the G1 SDK joint order")
        for key, ours in (("kp", KP), ("kd", KD)):
            theirs = meta.get(key)
            if theirs is not None and not np.allclose(np.asarray(theirs, dtype=np.float64), ours, rtol=GAIN_TOLERANCE):
                raise PolicySpecError(f"{self.path}: metadata {key} differs from mjlab's G1 gains; this adapter assumes them")

    # -- the embedded motion ----------------------------------------------------------------------

    def _run(self, obs: np.ndarray, step: int) -> list[np.ndarray]:
        feeds = {"obs": obs.astype(np.float32)[None], "time_step": np.array([[float(step)]], dtype=np.float32)}
        return self.session.run(None, feeds)

    def reference(self, step: int) -> HolosomaReference:
        """The embedded motion at `step` (the reference outputs do not depend on the observation)."""
        out = dict(zip([o.name for o in self.session.get_outputs()], self._run(np.zeros(OBS_SIZE), step)))
        return HolosomaReference(
            joint_pos=out["joint_pos"][0].astype(np.float64),
            joint_vel=out["joint_vel"][0].astype(np.float64),
            torso_pos=out["ref_pos_xyz"][0].astype(np.float64),
            torso_quat=rot.xyzw_to_wxyz(out["ref_quat_xyzw"][0].astype(np.float64)),
        )

    @property
    def step_index(self) -> int:
        return self._step

    # -- Controller -----------------------------------------------------------------------------

    def reset(self, state: RobotState, reference: list[ReferenceFrame] | None = None) -> None:
        self._step = 0
        self._last_action = np.zeros(NUM_JOINTS)
        self._yaw_robot0 = rot.quat_yaw_only(_torso_quat(state))
        self._yaw_ref0 = rot.quat_yaw_only(self.reference(0).torso_quat)

    def observation(self, state: RobotState, ref: HolosomaReference) -> np.ndarray:
        q_robot = rot.quat_mul(rot.quat_conj(self._yaw_robot0), _torso_quat(state))
        q_ref = rot.quat_mul(rot.quat_conj(self._yaw_ref0), ref.torso_quat)
        R = rot.quat_to_matrix(rot.quat_mul(rot.quat_conj(q_robot), q_ref))
        return np.concatenate(
            [
                self._last_action,
                state.imu_gyro,
                state.joint_pos - self.default,
                state.joint_vel,
                ref.joint_pos,
                ref.joint_vel,
                R[:, :2].reshape(-1),
            ]
        )

    def act(self, state: RobotState, reference: list[ReferenceFrame] | None = None) -> TrackerAction:
        step = min(self._step, DANCE_FRAMES - 1)
        obs = self.observation(state, self.reference(step))
        action = self._run(obs, step)[0][0].astype(np.float64)
        self._last_action = action
        self._step += 1
        return TrackerAction(self.default + action, raw_action=action)


def _torso_quat(state: RobotState) -> np.ndarray:
    if state.body_quat is None:
        raise ValueError("holosoma needs the torso orientation: RobotState.body_quat is missing (G1SimConfig(with_body_states=True))")
    return state.body_quat[ANCHOR_INDEX]
