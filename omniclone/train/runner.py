"""rsl_rl runners of the tracker: a progress bar and one log line per iteration, checkpoints, ONNX export.

`TeacherRunner` is mjlab's on-policy runner (PPO); `StudentRunner` is rsl_rl's distillation
runner, which loads the teacher from `teacher_checkpoint`. Both keep rsl_rl's tensorboard
logging, write `progress.jsonl` (one JSON record per iteration: mean reward, episode length,
per-term rewards, MPJPE on the training clips, losses, steps/s) and export the policy as
`teacher.onnx` / `student.onnx` with metadata next to each checkpoint.
"""

from __future__ import annotations

import contextlib
import io
import json
import statistics
import sys
import time
from pathlib import Path

import torch
from rsl_rl.runners import DistillationRunner
from rsl_rl.utils.logger import Logger

from mjlab.rl.runner import MjlabOnPolicyRunner

from omniclone.controller.export import export_policy_onnx, policy_metadata
from omniclone.controller.models import TransformerModel
from omniclone.controller.observations import layout_for
from omniclone.train.rl_cfg import strip_unset_model_options

MODEL_KEYS = ("actor", "critic", "student", "teacher")


def summarize_extras(ep_extras: list[dict]) -> dict[str, float]:
    """Mean of every logged episode value over the iteration (as rsl_rl's logger averages them)."""
    sums: dict[str, list[float]] = {}
    for info in ep_extras:
        for key, value in info.items():
            v = value.float().mean().item() if isinstance(value, torch.Tensor) else float(value)
            sums.setdefault(key, []).append(v)
    return {k: sum(v) / len(v) for k, v in sums.items()}


def format_progress(record: dict) -> str:
    """One line of the per-iteration log."""
    parts = [f"it {record['iteration']}", f"{record['steps_per_s']:.0f} steps/s"]
    if record.get("mean_reward") is not None:
        parts.append(f"reward {record['mean_reward']:.2f}")
        parts.append(f"ep len {record['mean_episode_length']:.0f}")
    if "mpjpe_mm" in record:
        parts.append(f"mpjpe {record['mpjpe_mm']:.0f} mm (root-rel {record['mpjpe_root_relative_mm']:.0f})")
    parts.append(" ".join(f"{k}={v:.3g}" for k, v in record["losses"].items()))
    terms = " ".join(f"{k}={v:.3f}" for k, v in record["reward_terms"].items())
    return " | ".join(parts) + ("\n    " + terms if terms else "")


class WallTimeBudgetReached(Exception):
    """Raised after the iteration that used up `max_wall_minutes` (a checkpoint has been saved)."""


class ProgressLogger(Logger):
    """rsl_rl's logger (tensorboard) with a tqdm bar and a compact line + JSON record per iteration instead of its block."""

    _bar = None
    deadline: float | None = None  # time.time() after which training stops
    on_deadline = None  # callback(iteration) that saves a checkpoint

    def log(self, it, start_it, total_it, collect_time, learn_time, loss_dict, learning_rate, action_std, rnd_weight, **kwargs) -> None:
        if self.writer is None:
            return
        extras = summarize_extras(self.ep_extras)
        steps = self.cfg["num_steps_per_env"] * self.num_envs * self.gpu_world_size
        record = {
            "iteration": it,
            "time": time.time(),
            "steps": self.tot_timesteps + steps,
            "steps_per_s": steps / max(collect_time + learn_time, 1e-9),
            "collect_s": collect_time,
            "learn_s": learn_time,
            "mean_reward": statistics.mean(self.rewbuffer) if self.rewbuffer else None,
            "mean_episode_length": statistics.mean(self.lenbuffer) if self.lenbuffer else None,
            "losses": {k: float(v) for k, v in loss_dict.items()},
            "learning_rate": float(learning_rate),
            "action_std": float(action_std.mean().item()),
            "reward_terms": {k.removeprefix("Episode_Reward/"): v for k, v in extras.items() if k.startswith("Episode_Reward/")},
        }
        for key in ("mpjpe_mm", "mpjpe_root_relative_mm"):
            if f"Metrics/motion/{key}" in extras:
                record[key] = extras[f"Metrics/motion/{key}"]
        with contextlib.redirect_stdout(io.StringIO()):
            super().log(it, start_it, total_it, collect_time, learn_time, loss_dict, learning_rate, action_std, rnd_weight, **kwargs)
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=total_it - start_it, desc="train-tracker", unit="it", file=sys.stderr, dynamic_ncols=True)
        self._bar.update(1)
        self._bar.write(format_progress(record), file=sys.stdout)
        with open(Path(self.log_dir) / "progress.jsonl", "a") as f:
            f.write(json.dumps(record) + "\n")
        if self.deadline is not None and time.time() > self.deadline and it + 1 < total_it:
            if self.on_deadline is not None:
                self.on_deadline(it)
            raise WallTimeBudgetReached(f"wall-time budget reached after iteration {it}")

    def stop_logging_writer(self) -> None:
        if self._bar is not None:
            self._bar.close()
        super().stop_logging_writer()
        if self.writer is not None and hasattr(self.writer, "flush"):
            self.writer.flush()


class _TrackerRunnerMixin:
    """What both runners share: the progress logger, env-state checkpoints and ONNX export at every save."""

    stage: str = "teacher"

    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu", registry_name: str | None = None) -> None:
        for key in MODEL_KEYS:
            if key in train_cfg:
                strip_unset_model_options(train_cfg[key])
        super().__init__(env, train_cfg, log_dir, device)
        self._use_progress_logger()

    def _use_progress_logger(self) -> None:
        old = self.logger
        self.logger = ProgressLogger(
            log_dir=old.log_dir,
            cfg=self.cfg,
            env_cfg=self.env.cfg,
            num_envs=self.env.num_envs,
            is_distributed=self.is_distributed,
            gpu_world_size=self.gpu_world_size,
            gpu_global_rank=self.gpu_global_rank,
            device=self.device,
        )
        self.logger.git_status_repos = old.git_status_repos
        minutes = float(self.cfg.get("max_wall_minutes") or 0.0)
        if minutes > 0:
            self.logger.deadline = time.time() + 60.0 * minutes
            self.logger.on_deadline = self._save_at_deadline

    def _save_at_deadline(self, it: int) -> None:
        self.current_learning_iteration = it
        self.save(str(Path(self.logger.log_dir) / f"model_{it}.pt"))

    def learn(self, num_learning_iterations: int, init_at_random_ep_len: bool = False) -> None:
        """rsl_rl's learning loop, ending early (checkpoint saved) when the wall-time budget is used up."""
        try:
            super().learn(num_learning_iterations, init_at_random_ep_len)
        except WallTimeBudgetReached as stop:
            print(f"[omniclone] {stop}; last checkpoint saved", flush=True)
            self.logger.stop_logging_writer()

    def save(self, path: str, infos: dict | None = None) -> None:
        saved = self.alg.save()
        saved["iter"] = self.current_learning_iteration
        saved["infos"] = {**(infos or {}), "env_state": {"common_step_counter": self.env.unwrapped.common_step_counter}, "stage": self.stage}
        torch.save(saved, path)
        self.export_onnx(Path(path).parent / f"{self.stage}.onnx")

    def export_onnx(self, path: str | Path, weights: str = "float32") -> Path:
        """Export the current policy (teacher actor or student) as ONNX with OmniClone's metadata."""
        policy = self.alg.get_policy()
        command = self.env.unwrapped.command_manager.get_term("motion")
        layout = layout_for(self.stage, tuple(command.cfg.future_offsets))
        arch = "transformer" if isinstance(policy, TransformerModel) else "mlp"
        extra = {"iteration": int(self.current_learning_iteration), "motion_source": str(command.cfg.motion_file)}
        was_training = policy.training
        policy.eval()
        try:
            return export_policy_onnx(policy, path, policy_metadata(layout, arch, extra), weights=weights)
        finally:
            policy.train(was_training)


class TeacherRunner(_TrackerRunnerMixin, MjlabOnPolicyRunner):
    """PPO on the privileged teacher observations."""

    stage = "teacher"


class StudentRunner(_TrackerRunnerMixin, DistillationRunner):
    """DAgger distillation of the teacher into the deployable student."""

    stage = "student"

    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu", registry_name: str | None = None) -> None:
        teacher = train_cfg.get("teacher_checkpoint") or ""
        super().__init__(env, train_cfg, log_dir, device, registry_name)
        if teacher:
            if not Path(teacher).is_file():
                raise FileNotFoundError(f"teacher checkpoint {teacher} does not exist")
            self.load(teacher, load_cfg={"teacher": True}, map_location=device)
