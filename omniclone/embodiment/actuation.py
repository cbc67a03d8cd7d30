"""`ActuationModel`: how a controller's raw actions become joint torques on the G1.

A policy is trained under one actuation: PD gains, default pose, action scale, torque limits,
physics step and decimation, and whether the damping term is integrated implicitly (MuJoCo's
position actuators under `implicitfast`, as mjlab trains) or explicitly (Euler: the PD torque is
held for the physics step, as a real motor driver does). A controller carries its model; every
runtime configures its PD from it (`configure_model` for MuJoCo, the gains the unitree back-end
sends), so a policy runs in the actuation it learned.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from omniclone.embodiment.g1 import ACTION_SCALE, DEFAULT_JOINT_POS, EFFORT_LIMIT, JOINT_NAMES, KD, KP, NUM_JOINTS
from omniclone.embodiment.timing import DECIMATION, PHYSICS_DT, POLICY_DT

DAMPING_MODES = ("implicit", "explicit")
_INTEGRATOR = {"implicit": mujoco.mjtIntegrator.mjINT_IMPLICITFAST, "explicit": mujoco.mjtIntegrator.mjINT_EULER}
_VECTORS = ("kp", "kd", "default_joint_pos", "action_scale", "torque_limit")


@dataclass(frozen=True, eq=False)
class ActuationModel:
    """PD actuation of the 29 joints, SDK order: q* = default + scale * clip(a), tau = clip(kp (q* - q) - kd qdot)."""

    name: str
    kp: np.ndarray
    kd: np.ndarray
    default_joint_pos: np.ndarray
    action_scale: np.ndarray
    torque_limit: np.ndarray
    physics_dt: float = PHYSICS_DT
    decimation: int = DECIMATION
    damping: str = "implicit"
    action_clip: float | None = None  # raw actions are clipped to +-this before scaling (None: not clipped)

    def __post_init__(self) -> None:
        for field in _VECTORS:
            value = np.array(getattr(self, field), dtype=np.float64).reshape(-1)
            if value.shape == (1,):
                value = np.full(NUM_JOINTS, value[0])
            if value.shape != (NUM_JOINTS,):
                raise ValueError(f"ActuationModel {self.name!r}: {field} has {value.size} values, expected {NUM_JOINTS}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"ActuationModel {self.name!r}: {field} holds NaN or inf")
            value.setflags(write=False)
            object.__setattr__(self, field, value)
        if self.damping not in DAMPING_MODES:
            raise ValueError(f"ActuationModel {self.name!r}: damping {self.damping!r}, expected one of {DAMPING_MODES}")
        if self.decimation < 1 or self.physics_dt <= 0:
            raise ValueError(f"ActuationModel {self.name!r}: decimation {self.decimation} and physics_dt {self.physics_dt} must be positive")
        if abs(self.physics_dt * self.decimation - POLICY_DT) > 1e-9:
            raise ValueError(f"ActuationModel {self.name!r}: physics_dt x decimation = {self.physics_dt * self.decimation:g} s, the policy period is {POLICY_DT} s")
        if np.any(self.torque_limit <= 0) or np.any(self.kp < 0) or np.any(self.kd < 0):
            raise ValueError(f"ActuationModel {self.name!r}: gains must be >= 0 and torque limits > 0")

    def targets(self, action):
        """PD position targets (…, 29) from raw actions (…, 29); numpy or torch."""
        if self.action_clip is not None:
            action = action.clip(-self.action_clip, self.action_clip)
        if hasattr(action, "new_tensor"):
            return action.new_tensor(self.default_joint_pos) + action.new_tensor(self.action_scale) * action
        return self.default_joint_pos + self.action_scale * np.asarray(action)

    def to_metadata(self) -> dict[str, object]:
        """A JSON-able dict (what a tracker's ONNX metadata stores under `actuation`)."""
        out: dict[str, object] = {"name": self.name, "joint_names": list(JOINT_NAMES)}
        out.update({f: getattr(self, f).tolist() for f in _VECTORS})
        out.update(physics_dt=self.physics_dt, decimation=self.decimation, damping=self.damping, action_clip=self.action_clip)
        return out

    @classmethod
    def from_metadata(cls, meta: dict, source: str = "metadata") -> "ActuationModel":
        """The model a `to_metadata` dict describes; a clear error names the missing or wrong field."""
        missing = [k for k in ("name", *_VECTORS, "physics_dt", "decimation", "damping") if k not in meta]
        if missing:
            raise ValueError(f"{source}: actuation lacks {missing}")
        if tuple(meta.get("joint_names", JOINT_NAMES)) != JOINT_NAMES:
            raise ValueError(f"{source}: actuation joint_names differ from omniclone.embodiment.JOINT_NAMES")
        clip = meta.get("action_clip")
        return cls(
            name=str(meta["name"]),
            **{f: np.asarray(meta[f], dtype=np.float64) for f in _VECTORS},
            physics_dt=float(meta["physics_dt"]),
            decimation=int(meta["decimation"]),
            damping=str(meta["damping"]),
            action_clip=None if clip is None else float(clip),
        )

    def same_as(self, other: "ActuationModel") -> bool:
        return (
            all(np.allclose(getattr(self, f), getattr(other, f), rtol=1e-9, atol=1e-12) for f in _VECTORS)
            and abs(self.physics_dt - other.physics_dt) < 1e-12
            and self.decimation == other.decimation
            and self.damping == other.damping
            and self.action_clip == other.action_clip
        )


# The embodiment's own actuation: mjlab's armature-based gains, knees-bent default, 200 Hz implicit PD.
MJLAB_ACTUATION = ActuationModel("mjlab", KP, KD, DEFAULT_JOINT_POS, ACTION_SCALE, EFFORT_LIMIT)


def configure_model(model: mujoco.MjModel, actuation: ActuationModel, actuator_ids: np.ndarray | None = None) -> mujoco.MjModel:
    """Set the joint position actuators, time step and integrator of a G1 `model` (in place) to `actuation`.

    The actuators are MuJoCo <position> actuators (tau = kp (ctrl - q) - kd qdot, force-limited); the
    implicit mode integrates the kd term implicitly (implicitfast), the explicit one holds the whole PD
    torque for each step (Euler; the G1 has no passive joint damping for Euler to treat implicitly).
    """
    ids = np.array([model.actuator(n).id for n in JOINT_NAMES]) if actuator_ids is None else actuator_ids
    model.actuator_gainprm[ids, 0] = actuation.kp
    model.actuator_biasprm[ids, 0] = 0.0
    model.actuator_biasprm[ids, 1] = -actuation.kp
    model.actuator_biasprm[ids, 2] = -actuation.kd
    model.actuator_forcelimited[ids] = 1
    model.actuator_forcerange[ids, 0] = -actuation.torque_limit
    model.actuator_forcerange[ids, 1] = actuation.torque_limit
    model.opt.timestep = actuation.physics_dt
    model.opt.integrator = _INTEGRATOR[actuation.damping]
    return model


def actuation_of(controller: object) -> ActuationModel:
    """The actuation model a controller carries (`controller.actuation`), the embodiment's when it has none."""
    model = getattr(controller, "actuation", None)
    return model if isinstance(model, ActuationModel) else MJLAB_ACTUATION
