"""The tracker's reward terms as small pure functions of tensors (batch first).

Tracking terms are Gaussian kernels exp(-e / std^2) of a squared error e, so a perfect state
scores 1 and the weight sets each term's maximum. Regularisers return a non-negative cost
that a negative weight turns into a penalty. `omniclone.train.mdp` feeds them from the env;
`omniclone.train.env_cfg.REWARD_TERMS` holds the paper's weights and our kernel widths.
"""

from __future__ import annotations

import torch


def exp_kernel(squared_error: torch.Tensor, std: float) -> torch.Tensor:
    return torch.exp(-squared_error / (std * std))


def quat_error_angle(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Rotation angle (rad, in [0, pi]) between unit quaternions a and b (…, 4)."""
    dot = torch.abs(torch.sum(a * b, dim=-1)).clamp(max=1.0)
    return 2.0 * torch.acos(dot)


# -- tracking ----------------------------------------------------------------------------------------------


def position_error_exp(ref: torch.Tensor, robot: torch.Tensor, std: float) -> torch.Tensor:
    """One body (B, 3): exp(-|p_ref - p|^2 / std^2)."""
    return exp_kernel(torch.sum(torch.square(ref - robot), dim=-1), std)


def orientation_error_exp(ref: torch.Tensor, robot: torch.Tensor, std: float) -> torch.Tensor:
    """One body (B, 4): exp(-angle^2 / std^2)."""
    return exp_kernel(quat_error_angle(ref, robot) ** 2, std)


def bodies_position_error_exp(ref: torch.Tensor, robot: torch.Tensor, std: float) -> torch.Tensor:
    """Several bodies (B, n, 3): exp(-mean_n |p_ref - p|^2 / std^2). Also for velocities (B, n, 3)."""
    return exp_kernel(torch.sum(torch.square(ref - robot), dim=-1).mean(-1), std)


def bodies_orientation_error_exp(ref: torch.Tensor, robot: torch.Tensor, std: float) -> torch.Tensor:
    """Several bodies (B, n, 4): exp(-mean_n angle^2 / std^2)."""
    return exp_kernel((quat_error_angle(ref, robot) ** 2).mean(-1), std)


# -- regularisers ---------------------------------------------------------------------------------------


def action_rate(action: torch.Tensor, previous_action: torch.Tensor) -> torch.Tensor:
    """Mean over joints of the squared change of the raw action between policy steps."""
    return torch.mean(torch.square(action - previous_action), dim=-1)


def joint_acceleration(joint_acc: torch.Tensor) -> torch.Tensor:
    """Sum of squared joint accelerations (rad^2/s^4)."""
    return torch.sum(torch.square(joint_acc), dim=-1)


def joint_position_limits(joint_pos: torch.Tensor, lower: torch.Tensor, upper: torch.Tensor) -> torch.Tensor:
    """Sum over joints of how far (rad) each angle is outside [lower, upper] (the soft limits)."""
    return torch.sum(torch.clamp(lower - joint_pos, min=0.0) + torch.clamp(joint_pos - upper, min=0.0), dim=-1)


def joint_velocity_limits(joint_vel: torch.Tensor, limit: torch.Tensor) -> torch.Tensor:
    """Sum over joints of how far (rad/s) each speed exceeds its limit."""
    return torch.sum(torch.clamp(torch.abs(joint_vel) - limit, min=0.0), dim=-1)


def action_limits(targets: torch.Tensor, lower: torch.Tensor, upper: torch.Tensor) -> torch.Tensor:
    """Sum over joints of how far (rad) the PD targets the actions ask for lie outside the joint range."""
    return torch.sum(torch.clamp(lower - targets, min=0.0) + torch.clamp(targets - upper, min=0.0), dim=-1)


def contact_air_time(first_contact: torch.Tensor, last_air_time: torch.Tensor, min_air_time: float) -> torch.Tensor:
    """Sum over feet touching down this step of how much shorter (s) than `min_air_time` their flight was.

    Penalises shuffling and foot chatter (touch-downs after a flight of a few milliseconds)
    while leaving real steps and standing feet alone. A touch-down without a recorded flight
    (`last_air_time` 0, as right after a reset) is not counted.
    """
    short = torch.clamp(min_air_time - last_air_time, min=0.0)
    flew = last_air_time > 0.0
    return torch.sum((first_contact & flew).to(short.dtype) * short, dim=-1)
