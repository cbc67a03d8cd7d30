"""The paper's domain-randomisation ranges and the pure sampling rules, shared by the mjlab and MuJoCo C back-ends.

Nothing here imports mjlab: the CPU back-end (`omniclone.train.mujoco_env`) applies the same
ranges and rules to per-env MuJoCo C models.
"""

from __future__ import annotations

import torch

# The paper's ranges.
ACTION_DELAY_S = (0.0, 0.02)
ACTION_NOISE_RAD = (0.0, 0.02)
MASS_SCALE = (0.9, 1.1)
MASS_BODIES = ("torso_link", "left_shoulder_yaw_link", "right_shoulder_yaw_link")
TORSO_COM_OFFSET_M = {0: (-0.075, 0.075), 1: (-0.1, 0.1), 2: (-0.1, 0.1)}
TORQUE_INJECTION_FRACTION = 0.02
FRICTION_RANGE = (0.3, 2.0)
# Collision geoms of ankle roll (feet), pelvis, hip roll, knee (shin and linkage brace) and elbow links.
FRICTION_GEOMS: dict[str, str] = {
    "feet": r"^(left|right)_foot[1-7]_collision$",
    "pelvis": r"^pelvis_collision$",
    "hip_roll": r"^(left|right)_hip_collision$",
    "knee": r"^(left|right)_(shin|linkage_brace)_collision$",
    "elbow": r"^(left|right)_elbow_yaw_collision$",
}
PD_GAIN_SCALE = (0.95, 1.05)
ARMATURE_SCALE = (0.995, 1.015)


# -- pure rules -----------------------------------------------------------------------------------------


def sample_delay_substeps(n: int, delay_range_s: tuple[float, float], physics_dt: float, device: str | torch.device = "cpu") -> torch.Tensor:
    """Per-env action delay in whole physics substeps: round(U(lo, hi) / physics_dt)."""
    lo, hi = delay_range_s
    seconds = torch.empty(n, device=device).uniform_(lo, hi)
    return torch.round(seconds / physics_dt).long()


def delayed_target(previous: torch.Tensor, current: torch.Tensor, substep: int, delay: torch.Tensor) -> torch.Tensor:
    """The target applied at `substep` of a policy step: the previous step's until `delay` substeps have passed."""
    return torch.where((substep < delay)[:, None], previous, current)


def sample_noise_scale(n: int, noise_range: tuple[float, float], device: str | torch.device = "cpu") -> torch.Tensor:
    return torch.empty(n, device=device).uniform_(*noise_range)


def action_noise(scale: torch.Tensor, num_joints: int) -> torch.Tensor:
    """Uniform noise within +-scale (per env) on each joint target."""
    return (2.0 * torch.rand(scale.shape[0], num_joints, device=scale.device) - 1.0) * scale[:, None]


def random_joint_torques(n: int, effort_limit: torch.Tensor, fraction: float) -> torch.Tensor:
    """U(-1, 1) x fraction x effort limit, per env and joint."""
    return (2.0 * torch.rand(n, effort_limit.numel(), device=effort_limit.device) - 1.0) * fraction * effort_limit
