"""Domain randomisation of the tracker task with the paper's ranges.

Model-field terms use mjlab's `dr` functions (startup events): link masses, torso CoM,
friction, PD gains, armature. Three are ours, because they act during the episode:
  - action delay U(0, 0.02) s, realised in physics substeps (0..4 at 200 Hz): the previous
    policy step's targets stay applied for the first `delay` substeps of each step;
  - action noise: per episode a scale ~ U(0, 0.02) rad, per step uniform noise within +-scale
    added to the PD targets;
  - random joint torques: per policy step, U(-1, 1) x 0.02 x effort limit on every joint.
The sampling and application rules are the pure functions below, tested on their own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import torch
from mjlab.envs.mdp import dr
from mjlab.envs.mdp.actions import JointPositionAction, JointPositionActionCfg
from mjlab.managers.event_manager import EventTermCfg
from mjlab.managers.scene_entity_config import SceneEntityCfg

from omniclone.embodiment.g1 import EFFORT_LIMIT

if TYPE_CHECKING:
    from mjlab.envs import ManagerBasedRlEnv

from omniclone.train.randomization_rules import (  # noqa: F401  (one definition for both back-ends)
    action_noise,
    delayed_target,
    random_joint_torques,
    sample_delay_substeps,
    sample_noise_scale,
    ACTION_DELAY_S,
    ACTION_NOISE_RAD,
    ARMATURE_SCALE,
    FRICTION_GEOMS,
    FRICTION_RANGE,
    MASS_BODIES,
    MASS_SCALE,
    PD_GAIN_SCALE,
    TORQUE_INJECTION_FRACTION,
    TORSO_COM_OFFSET_M,
)


# -- the action term with delay and noise -----------------------------------------------------------------------


class RandomizedJointPositionAction(JointPositionAction):
    """mjlab's joint-position action (target = default + scale * action) with action delay and noise."""

    cfg: "RandomizedJointPositionActionCfg"

    def __init__(self, cfg: "RandomizedJointPositionActionCfg", env: "ManagerBasedRlEnv") -> None:
        super().__init__(cfg, env)
        n = self.num_envs
        self._physics_dt = env.physics_dt
        self._decimation = env.cfg.decimation
        self._delay = sample_delay_substeps(n, cfg.delay_range_s, self._physics_dt, self.device)
        self._noise_scale = sample_noise_scale(n, cfg.noise_range, self.device)
        default = self._entity.data.default_joint_pos[:, self._target_ids]
        self._target = default.clone()
        self._previous_target = default.clone()
        self._substep = 0

    @property
    def delay_substeps(self) -> torch.Tensor:
        return self._delay

    def process_actions(self, actions: torch.Tensor) -> None:
        super().process_actions(actions)
        self._previous_target = self._target.clone()
        self._target = self._processed_actions + action_noise(self._noise_scale, self.action_dim)
        self._substep = 0

    def apply_actions(self) -> None:
        target = delayed_target(self._previous_target, self._target, self._substep, self._delay)
        self._substep += 1
        encoder_bias = self._entity.data.encoder_bias[:, self._target_ids]
        self._entity.set_joint_position_target(target - encoder_bias, joint_ids=self._target_ids)

    def reset(self, env_ids: torch.Tensor | slice | None = None) -> None:
        super().reset(env_ids)
        ids = torch.arange(self.num_envs, device=self.device) if env_ids is None or isinstance(env_ids, slice) else env_ids
        self._delay[ids] = sample_delay_substeps(len(ids), self.cfg.delay_range_s, self._physics_dt, self.device)
        self._noise_scale[ids] = sample_noise_scale(len(ids), self.cfg.noise_range, self.device)
        default = self._entity.data.default_joint_pos[ids][:, self._target_ids]
        self._target[ids] = default
        self._previous_target[ids] = default


@dataclass(kw_only=True)
class RandomizedJointPositionActionCfg(JointPositionActionCfg):
    delay_range_s: tuple[float, float] = ACTION_DELAY_S
    noise_range: tuple[float, float] = ACTION_NOISE_RAD

    def build(self, env: "ManagerBasedRlEnv") -> RandomizedJointPositionAction:
        return RandomizedJointPositionAction(self, env)


# -- the torque injection event -----------------------------------------------------------------------------------


def inject_joint_torques(env: "ManagerBasedRlEnv", env_ids: torch.Tensor | None, fraction: float = TORQUE_INJECTION_FRACTION, asset_name: str = "robot") -> None:
    """Write fresh random joint torques (fraction x effort limit) into qfrc_applied; held until the next call."""
    robot = env.scene[asset_name]
    limit = torch.tensor(EFFORT_LIMIT, dtype=torch.float32, device=env.device)
    dofs = robot.indexing.joint_v_adr.long()
    env.sim.data.qfrc_applied[:, dofs] = random_joint_torques(env.num_envs, limit, fraction)


# -- the event set ------------------------------------------------------------------------------------------------


def domain_randomization_events() -> dict[str, EventTermCfg]:
    """The paper's DR as mjlab event terms (the action delay and noise live in the action term)."""
    events: dict[str, EventTermCfg] = {
        # mass and inertia scaled together by exp(2 alpha) in MASS_SCALE (physically consistent, unlike mass alone)
        "link_mass": EventTermCfg(
            mode="startup",
            func=dr.pseudo_inertia,
            params={"asset_cfg": SceneEntityCfg("robot", body_names=MASS_BODIES), "alpha_range": tuple(0.5 * math.log(s) for s in MASS_SCALE)},
        ),
        "torso_com": EventTermCfg(
            mode="startup",
            func=dr.body_com_offset,
            params={"asset_cfg": SceneEntityCfg("robot", body_names=("torso_link",)), "ranges": TORSO_COM_OFFSET_M, "operation": "add"},
        ),
        "pd_gains": EventTermCfg(
            mode="startup",
            func=dr.pd_gains,
            params={"asset_cfg": SceneEntityCfg("robot", actuator_names=(".*",)), "kp_range": PD_GAIN_SCALE, "kd_range": PD_GAIN_SCALE, "operation": "scale"},
        ),
        "armature": EventTermCfg(
            mode="startup",
            func=dr.joint_armature,
            params={"asset_cfg": SceneEntityCfg("robot", joint_names=(".*",)), "ranges": ARMATURE_SCALE, "operation": "scale"},
        ),
        "torque_injection": EventTermCfg(mode="step", func=inject_joint_torques, params={"fraction": TORQUE_INJECTION_FRACTION}),
    }
    for name, pattern in FRICTION_GEOMS.items():
        events[f"friction_{name}"] = EventTermCfg(
            mode="startup",
            func=dr.geom_friction,
            params={"asset_cfg": SceneEntityCfg("robot", geom_names=(pattern,)), "ranges": FRICTION_RANGE, "operation": "abs", "shared_random": True},
        )
    return events
