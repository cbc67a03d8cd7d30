"""The motion command of the OmniClone task: mjlab's tracking `MotionCommand`, generalised to a motion library.

All clips of a library are concatenated frame by frame (at the policy rate) into the arrays
mjlab's command indexes, so every property of `MotionCommand` (reference and robot body
states, the re-anchored relative poses, the debug ghost) works unchanged on a global frame
index. What differs: each env tracks one clip and wraps to a newly sampled clip and frame at
the clip's end; start frames come from `omniclone.train.sampling` (recipe weights, failure-
adaptive bins); the future-frame window of the observations; episode-mean MPJPE metrics.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from mjlab.managers import CommandTerm
from mjlab.tasks.tracking.mdp.commands import MotionCommand, MotionCommandCfg
from mjlab.utils.lab_api.math import quat_from_euler_xyz, quat_mul, sample_uniform

from omniclone.controller.observations import DEFAULT_FUTURE_OFFSETS, RobotInputs, ReferenceWindow
from omniclone.embodiment.bodies import ANCHOR_BODY, TRACKED_BODIES
from omniclone.embodiment.timing import REFERENCE_HZ
from omniclone.motion.recipe import MotionLibrary, build_library, library_from_clips, load_recipe
from omniclone.train import sampling

if TYPE_CHECKING:
    from mjlab.envs import ManagerBasedRlEnv


def load_library(source: str | Path) -> MotionLibrary:
    """A motion library from a recipe YAML, or a single motion file (npz/csv/pkl) as a one-clip library."""
    from omniclone.motion.io import load_motion

    path = Path(source)
    if path.suffix.lower() in (".yaml", ".yml"):
        return build_library(load_recipe(path))
    clip = load_motion(path, fps=REFERENCE_HZ)
    clip.name = clip.name or path.stem
    return library_from_clips([clip])


class _LibraryArrays:
    """The library as the flat per-frame tensors `MotionCommand` reads (`MotionLoader`'s attributes)."""

    def __init__(self, library: MotionLibrary, body_indices: np.ndarray, device: str) -> None:
        clips = library.clips
        f32 = dict(dtype=torch.float32, device=device)
        cat = lambda arrays: torch.tensor(np.concatenate(arrays), **f32)  # noqa: E731
        self.joint_pos = cat([c.joint_pos for c in clips])
        self.joint_vel = cat([c.joint_vel for c in clips])
        self.body_pos_w = cat([c.body_pos[:, body_indices] for c in clips])
        self.body_quat_w = cat([c.body_quat[:, body_indices] for c in clips])
        self.body_lin_vel_w = cat([c.body_lin_vel[:, body_indices] for c in clips])
        self.body_ang_vel_w = cat([c.body_ang_vel[:, body_indices] for c in clips])
        self.time_step_total = int(self.joint_pos.shape[0])
        lengths = torch.tensor([c.num_frames for c in clips], dtype=torch.long, device=device)
        self.clip_length = lengths
        self.clip_start = torch.cumsum(lengths, 0) - lengths
        self.clip_end = self.clip_start + lengths
        self.clip_weight = torch.tensor(library.weights, dtype=torch.float32, device=device)
        self.clip_names = [c.name for c in clips]


# mjlab's MotionCommand.__init__ state that this command replaces, with what replaces it (its adaptive sampling
# over one motion file, whose methods this command overrides); tests/train/test_command_init.py checks the list.
REPLACED_MOTION_COMMAND_STATE: dict[str, str] = {
    "bin_count": "bins, omniclone.train.sampling's per-clip 1 s bins",
    "bin_failed_count": "failure_ema",
    "_current_bin_failed": "_failed_bins_this_step",
    "kernel": "no smoothing kernel: failure_ema per bin",
}


class MotionLibraryCommand(MotionCommand):
    """Reference motion for each env, drawn from a motion library (see the module docstring)."""

    cfg: "MotionLibraryCommandCfg"

    def __init__(self, cfg: "MotionLibraryCommandCfg", env: "ManagerBasedRlEnv") -> None:
        # Not MotionCommand.__init__: it loads `cfg.motion_file` as one npz (`MotionLoader`), where this command
        # loads a recipe or motion file as a library of clips, and it sets up mjlab's adaptive sampling and its
        # metrics, which this command replaces (REPLACED_MOTION_COMMAND_STATE). So the rest of the parent's state
        # is set here, attribute by attribute; tests/train/test_command_init.py reads mjlab's source and fails,
        # naming the attribute and mjlab's version, when the parent sets or reads one that is not.
        CommandTerm.__init__(self, cfg, env)
        self.robot = env.scene[cfg.entity_name]
        self.robot_anchor_body_index = self.robot.body_names.index(cfg.anchor_body_name)
        self.motion_anchor_body_index = cfg.body_names.index(cfg.anchor_body_name)
        if cfg.body_names[0] != "pelvis":
            raise ValueError(f"MotionLibraryCommandCfg.body_names must start with the root link 'pelvis', got {cfg.body_names[0]!r}")
        ids, _ = self.robot.find_bodies(cfg.body_names, preserve_order=True)
        self.body_indexes = torch.tensor(ids, dtype=torch.long, device=self.device)
        library = load_library(cfg.motion_file)
        self.library = library
        self.motion = _LibraryArrays(library, np.asarray(ids), self.device)
        self.future_offsets = torch.tensor(cfg.future_offsets, dtype=torch.long, device=self.device)

        n = self.num_envs
        self.time_steps = torch.zeros(n, dtype=torch.long, device=self.device)
        self.env_clip = torch.zeros(n, dtype=torch.long, device=self.device)
        nb = len(cfg.body_names)
        self.body_pos_relative_w = torch.zeros(n, nb, 3, device=self.device)
        self.body_quat_relative_w = torch.zeros(n, nb, 4, device=self.device)
        self.body_quat_relative_w[:, :, 0] = 1.0

        self.bin_frames = max(1, int(round(cfg.bin_seconds * REFERENCE_HZ)))
        self.bins = sampling.make_bins(self.motion.clip_length, self.motion.clip_weight, self.bin_frames)
        per_clip = torch.bincount(self.bins.clip, minlength=len(library.entries))
        self.clip_first_bin = torch.cumsum(per_clip, 0) - per_clip
        self.failure_ema = torch.zeros(self.bins.clip.numel(), device=self.device)
        self._failed_bins_this_step: list[torch.Tensor] = []

        for name in ("error_anchor_pos", "error_anchor_rot", "error_anchor_lin_vel", "error_anchor_ang_vel", "error_body_pos",
                     "error_body_rot", "error_body_lin_vel", "error_body_ang_vel", "error_joint_pos", "error_joint_vel",
                     "mpjpe_mm", "mpjpe_root_relative_mm", "sampling_entropy"):
            self.metrics[name] = torch.zeros(n, device=self.device)
        self._mpjpe_sum = torch.zeros(n, device=self.device)
        self._mpjpe_rel_sum = torch.zeros(n, device=self.device)
        self._mpjpe_steps = torch.zeros(n, device=self.device)
        self._ghost_model = None
        self._ghost_color = np.array(cfg.viz.ghost_color, dtype=np.float32)
        self._pending_forward = False

    # -- what the observations read -------------------------------------------------------------------

    def future_indices(self) -> torch.Tensor:
        """(num_envs, F) global frame index of each future offset, held at the clip's last frame."""
        last = self.motion.clip_end[self.env_clip] - 1
        return torch.minimum(self.time_steps[:, None] + self.future_offsets[None], last[:, None])

    def reference_window(self) -> ReferenceWindow:
        m = self.motion
        idx = self.future_indices()
        origins = self._env.scene.env_origins
        body_pos = m.body_pos_w[idx] + origins[:, None, None, :]
        return ReferenceWindow(
            joint_pos=m.joint_pos[idx],
            joint_vel=m.joint_vel[idx],
            root_pos=body_pos[:, :, 0],
            root_quat=m.body_quat_w[idx, 0],
            root_lin_vel=m.body_lin_vel_w[idx, 0],
            body_pos=body_pos,
            body_quat=m.body_quat_w[idx],
            body_lin_vel=self.body_lin_vel_w,
            body_ang_vel=self.body_ang_vel_w,
        )

    def robot_inputs(self) -> RobotInputs:
        data = self.robot.data
        return RobotInputs(
            joint_pos=data.joint_pos,
            joint_vel=data.joint_vel,
            root_quat=data.root_link_quat_w,
            root_ang_vel_b=data.root_link_ang_vel_b,
            root_pos=data.root_link_pos_w,
            root_lin_vel=data.root_link_lin_vel_w,
            body_pos=self.robot_body_pos_w,
            body_quat=self.robot_body_quat_w,
            body_lin_vel=self.robot_body_lin_vel_w,
            body_ang_vel=self.robot_body_ang_vel_w,
        )

    # -- sampling -------------------------------------------------------------------------------------------

    def sampling_probabilities(self) -> torch.Tensor:
        if self.cfg.sampling_mode == "uniform":
            return self.bins.base / self.bins.base.sum()
        return sampling.sampling_probabilities(self.bins.base, self.failure_ema, self.cfg.adaptive_share)

    def _current_bins(self, env_ids: torch.Tensor) -> torch.Tensor:
        clip = self.env_clip[env_ids]
        in_clip = self.time_steps[env_ids] - self.motion.clip_start[clip]
        in_clip = torch.clamp(in_clip, min=0)
        in_clip = torch.minimum(in_clip, self.motion.clip_length[clip] - 1)
        return sampling.bin_of(in_clip, clip, self.clip_first_bin, self.bin_frames)

    def _resample_command(self, env_ids: torch.Tensor) -> None:
        if len(env_ids) == 0:
            return
        failed = self._env.termination_manager.terminated[env_ids]
        if torch.any(failed):
            self._failed_bins_this_step.append(self._current_bins(env_ids[failed]))
        if self.cfg.sampling_mode == "start":
            clip = torch.multinomial(self.motion.clip_weight, len(env_ids), replacement=True)
            frame = torch.zeros_like(clip)
        else:
            p = self.sampling_probabilities()
            clip, frame = sampling.sample_frames(self.bins, p, len(env_ids))
            self.metrics["sampling_entropy"][:] = sampling.sampling_entropy(p)
        self.env_clip[env_ids] = clip
        self.time_steps[env_ids] = self.motion.clip_start[clip] + frame
        self._place_robot_on_reference(env_ids)
        self._pending_forward = True

    def _place_robot_on_reference(self, env_ids: torch.Tensor) -> None:
        """Write the reference state of the sampled frame, perturbed by the pose/velocity/joint ranges, to the sim."""
        n = len(env_ids)
        keys = ("x", "y", "z", "roll", "pitch", "yaw")
        pose = torch.tensor([self.cfg.pose_range.get(k, (0.0, 0.0)) for k in keys], device=self.device)
        vel = torch.tensor([self.cfg.velocity_range.get(k, (0.0, 0.0)) for k in keys], device=self.device)
        dp = sample_uniform(pose[:, 0], pose[:, 1], (n, 6), device=self.device)
        dv = sample_uniform(vel[:, 0], vel[:, 1], (n, 6), device=self.device)
        root_pos = self.body_pos_w[env_ids, 0] + dp[:, :3]
        root_quat = quat_mul(quat_from_euler_xyz(dp[:, 3], dp[:, 4], dp[:, 5]), self.body_quat_w[env_ids, 0])
        root_lin_vel = self.body_lin_vel_w[env_ids, 0] + dv[:, :3]
        root_ang_vel = self.body_ang_vel_w[env_ids, 0] + dv[:, 3:]
        lo, hi = self.cfg.joint_position_range
        joint_pos = self.joint_pos[env_ids] + sample_uniform(lo, hi, (n, self.joint_pos.shape[1]), device=self.device)
        self._write_reference_state_to_sim(env_ids, root_pos, root_quat, root_lin_vel, root_ang_vel, joint_pos, self.joint_vel[env_ids])

    def reset_to_frame(self, env_ids: torch.Tensor, frame: int) -> None:
        """Put envs exactly on global library frame `frame` (no perturbation)."""
        clip = torch.searchsorted(self.motion.clip_end, torch.tensor([frame], device=self.device), right=True)
        self.env_clip[env_ids] = clip.clamp(max=len(self.library.entries) - 1)
        super().reset_to_frame(env_ids, frame)

    # -- stepping ---------------------------------------------------------------------------------------------

    def _update_command(self, env_ids: torch.Tensor | None = None) -> None:
        if env_ids is None:
            self.time_steps += 1
        else:
            self.time_steps[env_ids] += 1
        ended = torch.where(self.time_steps >= self.motion.clip_end[self.env_clip])[0]
        if ended.numel() > 0:
            self._resample_command(ended)
        if self._pending_forward:
            self._pending_forward = False
            self._env.sim.forward()
        self.update_relative_body_poses()
        if env_ids is None and self.cfg.sampling_mode == "adaptive":
            failed = torch.cat(self._failed_bins_this_step) if self._failed_bins_this_step else torch.zeros(0, dtype=torch.long, device=self.device)
            self.failure_ema = sampling.update_failure_ema(self.failure_ema, failed, self.cfg.adaptive_alpha)
            self._failed_bins_this_step.clear()

    def _update_metrics(self) -> None:
        super()._update_metrics()
        err = torch.norm(self.body_pos_w - self.robot_body_pos_w, dim=-1).mean(-1) * 1000.0
        err_rel = torch.norm(self.body_pos_relative_w - self.robot_body_pos_w, dim=-1).mean(-1) * 1000.0
        self._mpjpe_sum += err
        self._mpjpe_rel_sum += err_rel
        self._mpjpe_steps += 1.0

    def reset(self, env_ids: torch.Tensor | slice | None) -> dict[str, float]:
        if env_ids is None or isinstance(env_ids, slice):
            env_ids = torch.arange(self.num_envs, device=self.device)
        steps = torch.clamp(self._mpjpe_steps[env_ids], min=1.0)
        self.metrics["mpjpe_mm"][env_ids] = self._mpjpe_sum[env_ids] / steps
        self.metrics["mpjpe_root_relative_mm"][env_ids] = self._mpjpe_rel_sum[env_ids] / steps
        self._mpjpe_sum[env_ids] = 0.0
        self._mpjpe_rel_sum[env_ids] = 0.0
        self._mpjpe_steps[env_ids] = 0.0
        return super().reset(env_ids)


@dataclass(kw_only=True)
class MotionLibraryCommandCfg(MotionCommandCfg):
    """`motion_file`: a recipe YAML (recipes/tracker/*.yaml) or one motion file."""

    entity_name: str = "robot"
    anchor_body_name: str = ANCHOR_BODY
    body_names: tuple[str, ...] = TRACKED_BODIES
    future_offsets: tuple[int, ...] = DEFAULT_FUTURE_OFFSETS
    bin_seconds: float = 1.0
    adaptive_share: float = 0.5
    adaptive_alpha: float = 0.001

    def build(self, env: "ManagerBasedRlEnv") -> MotionLibraryCommand:
        return MotionLibraryCommand(self, env)
