"""mjlab term functions of the OmniClone task: observations and rewards read from the env, computed by pure functions.

Observation terms call the controller's builders (`omniclone.controller.observations`), the very
functions the 50 Hz controller runs on numpy; reward terms call `omniclone.train.rewards`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import torch
from mjlab.utils.lab_api.math import quat_apply, quat_inv, quat_mul, yaw_quat

from omniclone.controller import observations as obs
from omniclone.embodiment.bodies import END_EFFECTORS
from omniclone.embodiment.g1 import VELOCITY_LIMIT, joint_limits
from omniclone.train import rewards as R
from omniclone.train.command import MotionLibraryCommand

if TYPE_CHECKING:
    from mjlab.envs import ManagerBasedRlEnv

COMMAND = "motion"


def _command(env: "ManagerBasedRlEnv", command_name: str = COMMAND) -> MotionLibraryCommand:
    return cast(MotionLibraryCommand, env.command_manager.get_term(command_name))


# -- observations -------------------------------------------------------------------------------------------


def obs_proprio(env: "ManagerBasedRlEnv", command_name: str = COMMAND) -> torch.Tensor:
    return obs.proprio_token(_command(env, command_name).robot_inputs(), env.action_manager.action)


def obs_privileged(env: "ManagerBasedRlEnv", command_name: str = COMMAND) -> torch.Tensor:
    return obs.privileged_token(_command(env, command_name).robot_inputs())


def obs_ref_joints(env: "ManagerBasedRlEnv", command_name: str = COMMAND) -> torch.Tensor:
    return obs.reference_joint_token(_command(env, command_name).reference_window())


def obs_ref_bodies(env: "ManagerBasedRlEnv", command_name: str = COMMAND) -> torch.Tensor:
    cmd = _command(env, command_name)
    return obs.reference_body_token(cmd.robot_inputs(), cmd.reference_window())


def obs_student_reference(env: "ManagerBasedRlEnv", command_name: str = COMMAND) -> torch.Tensor:
    return obs.student_reference_token(_command(env, command_name).reference_window())


# -- tracking rewards -------------------------------------------------------------------------------------------


def _body_ids(cmd: MotionLibraryCommand, names: tuple[str, ...] | None) -> list[int] | slice:
    if names is None:
        return slice(None)
    return [cmd.cfg.body_names.index(n) for n in names]


def torso_position(env, std: float, command_name: str = COMMAND) -> torch.Tensor:
    cmd = _command(env, command_name)
    return R.position_error_exp(cmd.anchor_pos_w, cmd.robot_anchor_pos_w, std)


def torso_orientation(env, std: float, command_name: str = COMMAND) -> torch.Tensor:
    cmd = _command(env, command_name)
    return R.orientation_error_exp(cmd.anchor_quat_w, cmd.robot_anchor_quat_w, std)


def body_relative_position(env, std: float, body_names: tuple[str, ...] | None = None, command_name: str = COMMAND) -> torch.Tensor:
    """Reference body positions re-anchored to the robot's torso (xy, yaw) against the robot's."""
    cmd = _command(env, command_name)
    ids = _body_ids(cmd, body_names)
    return R.bodies_position_error_exp(cmd.body_pos_relative_w[:, ids], cmd.robot_body_pos_w[:, ids], std)


def body_relative_orientation(env, std: float, body_names: tuple[str, ...] | None = None, command_name: str = COMMAND) -> torch.Tensor:
    cmd = _command(env, command_name)
    ids = _body_ids(cmd, body_names)
    return R.bodies_orientation_error_exp(cmd.body_quat_relative_w[:, ids], cmd.robot_body_quat_w[:, ids], std)


def _heading_delta(cmd: MotionLibraryCommand) -> torch.Tensor:
    """Yaw rotation taking the reference torso heading to the robot's (as the relative poses use)."""
    return yaw_quat(quat_mul(cmd.robot_anchor_quat_w, quat_inv(cmd.anchor_quat_w)))


def body_global_linear_velocity(env, std: float, body_names: tuple[str, ...] | None = None, command_name: str = COMMAND) -> torch.Tensor:
    cmd = _command(env, command_name)
    ids = _body_ids(cmd, body_names)
    return R.bodies_position_error_exp(cmd.body_lin_vel_w[:, ids], cmd.robot_body_lin_vel_w[:, ids], std)


def body_global_angular_velocity(env, std: float, body_names: tuple[str, ...] | None = None, command_name: str = COMMAND) -> torch.Tensor:
    cmd = _command(env, command_name)
    ids = _body_ids(cmd, body_names)
    return R.bodies_position_error_exp(cmd.body_ang_vel_w[:, ids], cmd.robot_body_ang_vel_w[:, ids], std)


def body_relative_linear_velocity(env, std: float, body_names: tuple[str, ...] = END_EFFECTORS, command_name: str = COMMAND) -> torch.Tensor:
    """Reference velocities turned by the heading difference (the frame of the relative poses) against the robot's."""
    cmd = _command(env, command_name)
    ids = _body_ids(cmd, body_names)
    d = _heading_delta(cmd)[:, None, :].expand(-1, len(ids), -1)
    return R.bodies_position_error_exp(quat_apply(d, cmd.body_lin_vel_w[:, ids]), cmd.robot_body_lin_vel_w[:, ids], std)


def body_relative_angular_velocity(env, std: float, body_names: tuple[str, ...] = END_EFFECTORS, command_name: str = COMMAND) -> torch.Tensor:
    cmd = _command(env, command_name)
    ids = _body_ids(cmd, body_names)
    d = _heading_delta(cmd)[:, None, :].expand(-1, len(ids), -1)
    return R.bodies_position_error_exp(quat_apply(d, cmd.body_ang_vel_w[:, ids]), cmd.robot_body_ang_vel_w[:, ids], std)


# -- regularisers -------------------------------------------------------------------------------------------------


def action_rate(env) -> torch.Tensor:
    return R.action_rate(env.action_manager.action, env.action_manager.prev_action)


def joint_acceleration(env, asset_name: str = "robot") -> torch.Tensor:
    return R.joint_acceleration(env.scene[asset_name].data.joint_acc)


def joint_position_limits(env, asset_name: str = "robot") -> torch.Tensor:
    limits = env.scene[asset_name].data.soft_joint_pos_limits
    return R.joint_position_limits(env.scene[asset_name].data.joint_pos, limits[..., 0], limits[..., 1])


def joint_velocity_limits(env, asset_name: str = "robot") -> torch.Tensor:
    limit = torch.tensor(VELOCITY_LIMIT, dtype=torch.float32, device=env.device)
    return R.joint_velocity_limits(env.scene[asset_name].data.joint_vel, limit)


def action_limits(env, action_name: str = "joint_pos") -> torch.Tensor:
    term = env.action_manager.get_term(action_name)
    lim = joint_limits()
    lower = torch.tensor(lim.lower, dtype=torch.float32, device=env.device)
    upper = torch.tensor(lim.upper, dtype=torch.float32, device=env.device)
    return R.action_limits(term._processed_actions, lower, upper)


def contact_air_time(env, sensor_name: str, min_air_time: float) -> torch.Tensor:
    sensor = env.scene[sensor_name]
    first = sensor.compute_first_contact(env.step_dt)
    return R.contact_air_time(first, sensor.data.last_air_time, min_air_time)
