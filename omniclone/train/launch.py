"""`train_tracker`: one teacher or student training run on mjlab + rsl_rl, on the CPU, one GPU or several.

It builds the task's env and runner configs, then hands them to mjlab's training entry
(`mjlab.scripts.train.run_train`) exactly as mjlab's launcher does: directly for the CPU or one
GPU, through torchrunx with one worker per GPU for several (rsl_rl then averages gradients
across ranks and only rank 0 logs and saves).
"""

from __future__ import annotations

import logging
import os
import re
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

STAGES = ("teacher", "student")


@dataclass
class TrainTrackerOptions:
    motion: str  # recipe YAML or motion file
    stage: str = "teacher"
    teacher: str | None = None  # teacher checkpoint (stage student)
    teacher_architecture: str = "transformer"
    num_envs: int = 64
    device: str = "cpu"  # cpu | cuda
    gpus: tuple[int, ...] = (0,)
    iterations: int = 1000
    architecture: str = "transformer"
    log_root: str = "outputs/tracker"
    run_name: str = ""
    resume: str | None = None  # run directory or checkpoint to continue
    seed: int = 42
    randomize: bool = True
    save_interval: int = 100
    num_steps_per_env: int = 24
    max_minutes: float = 0.0  # wall-time budget (0: none); training stops with a checkpoint when it is used up


def build_train_config(opts: TrainTrackerOptions):
    """mjlab's TrainConfig for the options (env config, runner config, GPUs)."""
    from mjlab.scripts.train import TrainConfig

    from omniclone.train.env_cfg import tracker_env_cfg
    from omniclone.train.rl_cfg import student_distillation_cfg, teacher_ppo_cfg

    if opts.stage not in STAGES:
        raise ValueError(f"stage must be one of {STAGES}, got {opts.stage!r}")
    if not Path(opts.motion).is_file():
        raise FileNotFoundError(f"motion source {opts.motion} does not exist (a recipe .yaml or a motion file)")
    env = tracker_env_cfg(opts.motion, num_envs=opts.num_envs, randomize=opts.randomize)
    offsets = env.commands["motion"].future_offsets
    if opts.stage == "teacher":
        agent = teacher_ppo_cfg(opts.architecture, offsets, opts.iterations)
    else:
        if not opts.teacher and not opts.resume:
            raise ValueError("stage student needs --teacher CHECKPOINT (a teacher model_*.pt)")
        agent = student_distillation_cfg(opts.architecture, opts.teacher_architecture, offsets, str(opts.teacher or ""), opts.iterations)
    agent.seed = opts.seed
    agent.save_interval = opts.save_interval
    agent.num_steps_per_env = opts.num_steps_per_env
    agent.max_wall_minutes = opts.max_minutes
    agent.run_name = opts.run_name
    agent.experiment_name = f"{Path(opts.motion).stem.removesuffix('.mjlab')}_{opts.stage}"
    log_root = opts.log_root
    if opts.resume:
        run_dir = Path(opts.resume)
        checkpoint = None
        if run_dir.is_file():
            checkpoint, run_dir = run_dir, run_dir.parent
        if not run_dir.is_dir():
            raise FileNotFoundError(f"--resume {opts.resume}: no such run directory or checkpoint")
        agent.resume = True
        agent.load_run = "^" + re.escape(run_dir.name) + "$"
        agent.load_checkpoint = re.escape(checkpoint.name) if checkpoint else r"model_.*\.pt"
        agent.experiment_name = run_dir.parent.name
        log_root = str(run_dir.parent.parent)
    gpu_ids = None if opts.device == "cpu" else (list(opts.gpus) if opts.gpus else "all")
    return TrainConfig(env=env, agent=agent, log_root=log_root, gpu_ids=gpu_ids)


def train_tracker(opts: TrainTrackerOptions) -> Path:
    """Run one training; returns the run directory (checkpoints, tensorboard, progress.jsonl, ONNX)."""
    from mjlab.scripts.train import run_train
    from mjlab.utils.gpu import select_gpus

    from omniclone.train.task import TASKS

    cfg = build_train_config(opts)
    log_dir = (Path(cfg.log_root) / cfg.agent.experiment_name).resolve() / (
        datetime.now().strftime("%Y-%m-%d_%H-%M-%S") + (f"_{cfg.agent.run_name}" if cfg.agent.run_name else "")
    )
    selected, num_gpus = select_gpus(cfg.gpu_ids)
    os.environ["CUDA_VISIBLE_DEVICES"] = "" if selected is None else ",".join(map(str, selected))
    task = TASKS[opts.stage]
    if num_gpus <= 1:
        run_train(task, cfg, log_dir)
    else:
        import torchrunx

        logging.basicConfig(level=logging.INFO)
        os.environ.setdefault("TORCHRUNX_LOG_DIR", str(log_dir / "torchrunx"))
        torchrunx.Launcher(
            hostnames=["localhost"],
            workers_per_host=num_gpus,
            backend=None,  # rsl_rl initialises the process group itself
            copy_env_vars=torchrunx.DEFAULT_ENV_VARS_FOR_COPY + ("MUJOCO*",),
        ).run(run_train, task, cfg, log_dir)
    return log_dir


def latest_checkpoint(run_dir: str | Path) -> Path:
    """The highest-numbered model_*.pt of a run."""
    found = sorted(Path(run_dir).glob("model_*.pt"), key=lambda p: int(p.stem.split("_")[1]))
    if not found:
        raise FileNotFoundError(f"no model_*.pt checkpoint in {run_dir}")
    return found[-1]
