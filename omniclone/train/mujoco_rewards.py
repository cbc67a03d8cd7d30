"""The tracker's reward on the MuJoCo C back-end: `train.env_cfg.REWARD_TERMS` (names, weights, kernel widths)
fed from `MujocoTrackingEnv`'s arrays instead of mjlab's managers, through the same pure functions of
`train.rewards`.

The feeds mirror `train.mdp`: whole-body terms compare the robot with the reference in the world frame,
the relative terms with the reference re-anchored onto the robot's torso (its xy and heading, the
reference's height: BeyondMimic's relative poses), and the end-effector velocity terms with reference
velocities turned by the heading difference. Each step's reward is sum(weight x term) x policy dt,
as mjlab's reward manager sums it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import torch

from omniclone.embodiment.bodies import ANCHOR_BODY, TRACKED_BODIES
from omniclone.embodiment.g1 import VELOCITY_LIMIT, joint_limits
from omniclone.rotations import quat_apply, quat_conj, quat_mul, quat_yaw_only
from omniclone.sim.g1sim import body_velocities
from omniclone.train import rewards as R

if TYPE_CHECKING:
    from omniclone.train.mujoco_env import MujocoTrackingEnv

ANCHOR = TRACKED_BODIES.index(ANCHOR_BODY)


@dataclass
class RewardInputs:
    """One batch's robot and reference quantities (world frame, tracked bodies), as the terms read them."""

    body_pos: np.ndarray  # (B, n, 3) robot
    body_quat: np.ndarray  # (B, n, 4)
    body_lin_vel: np.ndarray  # (B, n, 3)
    body_ang_vel: np.ndarray  # (B, n, 3)
    ref_body_pos: np.ndarray  # (B, n, 3) reference
    ref_body_quat: np.ndarray
    ref_body_lin_vel: np.ndarray
    ref_body_ang_vel: np.ndarray
    action: np.ndarray  # (B, 29) raw actions of this and the previous policy step
    previous_action: np.ndarray
    targets: np.ndarray  # (B, 29) PD targets the actions ask for
    joint_pos: np.ndarray
    joint_vel: np.ndarray
    joint_acc: np.ndarray
    first_contact: np.ndarray  # (B, feet) touched down during this policy step
    last_air_time: np.ndarray  # (B, feet) s, the flight that ended at the latest touch-down

    @cached_property
    def heading(self) -> np.ndarray:
        """(B, 4) yaw rotation taking the reference torso's heading to the robot's (computed once per `weighted_terms`)."""
        return quat_yaw_only(quat_mul(self.body_quat[:, ANCHOR], quat_conj(self.ref_body_quat[:, ANCHOR])))

    @cached_property
    def relative(self) -> tuple[np.ndarray, np.ndarray]:
        """Reference body positions and orientations re-anchored onto the robot's torso (xy and heading), once per `weighted_terms`."""
        d = self.heading[:, None, :]
        anchor = self.body_pos[:, ANCHOR].copy()
        anchor[:, 2] = self.ref_body_pos[:, ANCHOR, 2]
        n = self.ref_body_pos.shape[1]
        dn = np.broadcast_to(d, (len(d), n, 4))
        pos = anchor[:, None, :] + quat_apply(dn, self.ref_body_pos - self.ref_body_pos[:, ANCHOR : ANCHOR + 1])
        return pos, quat_mul(dn, self.ref_body_quat)


def inputs_of(env: "MujocoTrackingEnv") -> RewardInputs:
    """The env batch's reward inputs after a step (before any reset), against its current reference frame."""
    g = env.frame_indices()
    lin, ang = body_velocities(env.cvel, env.xpos, env.root_com)
    lib = env.lib
    return RewardInputs(
        body_pos=env.xpos, body_quat=env.xquat, body_lin_vel=lin, body_ang_vel=ang,
        ref_body_pos=lib.body_pos[g], ref_body_quat=lib.body_quat[g], ref_body_lin_vel=lib.body_lin_vel[g],
        ref_body_ang_vel=lib.body_ang_vel[g], action=env.action, previous_action=env.previous_action, targets=env.targets,
        joint_pos=env.qpos[:, env._jq], joint_vel=env.qvel[:, env._jv], joint_acc=env.joint_acc,
        first_contact=env.first_contact, last_air_time=env.last_air_time,
    )


def _t(x: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.array(x, dtype=np.float64))  # a copy: inputs may be read-only broadcast views


def _ids(body_names: tuple[str, ...] | None) -> list[int] | slice:
    return slice(None) if body_names is None else [TRACKED_BODIES.index(n) for n in body_names]


def _turned(x: RewardInputs, v: np.ndarray, ids) -> np.ndarray:
    d = x.heading[:, None, :]
    v = v[:, ids]
    return quat_apply(np.broadcast_to(d, v.shape[:-1] + (4,)), v)


_LIMITS = joint_limits()


def soft_joint_limits() -> tuple[np.ndarray, np.ndarray]:
    """The joint range shrunk about its middle by mjlab's G1 `soft_joint_pos_limit_factor` (what the mjlab task penalises)."""
    from mjlab.asset_zoo.robots.unitree_g1.g1_constants import G1_ARTICULATION

    f = G1_ARTICULATION.soft_joint_pos_limit_factor
    mid, half = (_LIMITS.lower + _LIMITS.upper) / 2, (_LIMITS.upper - _LIMITS.lower) / 2
    return mid - f * half, mid + f * half

Feed = Callable[..., torch.Tensor]

# name in REWARD_TERMS -> feed(inputs, **params); each mirrors the mdp function of the same row
FEEDS: dict[str, Feed] = {
    "torso_position": lambda x, std: R.position_error_exp(_t(x.ref_body_pos[:, ANCHOR]), _t(x.body_pos[:, ANCHOR]), std),
    "torso_orientation": lambda x, std: R.orientation_error_exp(_t(x.ref_body_quat[:, ANCHOR]), _t(x.body_quat[:, ANCHOR]), std),
    "body_linear_velocity": lambda x, std, body_names=None: R.bodies_position_error_exp(
        _t(x.ref_body_lin_vel[:, _ids(body_names)]), _t(x.body_lin_vel[:, _ids(body_names)]), std),
    "body_angular_velocity": lambda x, std, body_names=None: R.bodies_position_error_exp(
        _t(x.ref_body_ang_vel[:, _ids(body_names)]), _t(x.body_ang_vel[:, _ids(body_names)]), std),
    "body_position": lambda x, std, body_names=None: R.bodies_position_error_exp(
        _t(x.relative[0][:, _ids(body_names)]), _t(x.body_pos[:, _ids(body_names)]), std),
    "body_orientation": lambda x, std, body_names=None: R.bodies_orientation_error_exp(
        _t(x.relative[1][:, _ids(body_names)]), _t(x.body_quat[:, _ids(body_names)]), std),
    "ee_linear_velocity": lambda x, std, body_names: R.bodies_position_error_exp(
        _t(_turned(x, x.ref_body_lin_vel, _ids(body_names))), _t(x.body_lin_vel[:, _ids(body_names)]), std),
    "ee_angular_velocity": lambda x, std, body_names: R.bodies_position_error_exp(
        _t(_turned(x, x.ref_body_ang_vel, _ids(body_names))), _t(x.body_ang_vel[:, _ids(body_names)]), std),
    "action_rate": lambda x: R.action_rate(_t(x.action), _t(x.previous_action)),
    "contact_air_time": lambda x, sensor_name, min_air_time: R.contact_air_time(
        torch.from_numpy(x.first_contact), _t(x.last_air_time), min_air_time),
    "joint_acceleration": lambda x: R.joint_acceleration(_t(x.joint_acc)),
    "joint_position_limits": lambda x: R.joint_position_limits(_t(x.joint_pos), *map(_t, soft_joint_limits())),
    "joint_velocity_limits": lambda x: R.joint_velocity_limits(_t(x.joint_vel), _t(np.asarray(VELOCITY_LIMIT))),
    "action_limits": lambda x: R.action_limits(_t(x.targets), _t(_LIMITS.lower), _t(_LIMITS.upper)),
}
FEEDS["ee_position"] = FEEDS["body_position"]
FEEDS["ee_orientation"] = FEEDS["body_orientation"]


def reward_table() -> dict[str, tuple[float, dict]]:
    """(weight, params) of every term, from the one table in `train.env_cfg` (which needs mjlab importable)."""
    from omniclone.train.env_cfg import REWARD_TERMS

    missing = set(REWARD_TERMS) ^ set(FEEDS)
    if missing:
        raise KeyError(f"reward terms without a MuJoCo feed or feeds without a term: {sorted(missing)}")
    return {name: (float(w), dict(p)) for name, (_, w, p) in REWARD_TERMS.items()}


def weighted_terms(x: RewardInputs, dt: float, table: dict[str, tuple[float, dict]] | None = None) -> dict[str, np.ndarray]:
    """Each term's weight x value x dt (B,); their sum is the step's reward."""
    table = reward_table() if table is None else table
    for derived in ("heading", "relative"):  # the body arrays may have changed since the last call
        x.__dict__.pop(derived, None)
    return {name: (w * dt * FEEDS[name](x, **params)).numpy() for name, (w, params) in table.items()}


_TABLE: dict[str, tuple[float, dict]] | None = None


def reward_terms(env: "MujocoTrackingEnv") -> dict[str, np.ndarray]:
    """The env batch's weighted reward terms for the step just taken."""
    global _TABLE
    if _TABLE is None:
        _TABLE = reward_table()
    dt = env.actuation.physics_dt * env.actuation.decimation
    return weighted_terms(inputs_of(env), dt, _TABLE)
