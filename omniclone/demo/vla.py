"""Stage 3: ACT post-trained from scratch on the recorded task episodes (`omniclone vla-train` with the task's
recipe) and evaluated on unseen layouts (`omniclone task eval`: vla-serve's loop, chunk 16, exec 8), both as the
user would run them.

Each runs as a child process of the same interpreter, so the figures are those of the real commands and the
demo's own process holds no torch state between them.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

import omniclone
from omniclone.demo.config import TASK

# the task's ACT recipe: its images.size makes vla-train's dataset view hold downscaled copies of the videos
ACT_RECIPE = Path(omniclone.__file__).resolve().parents[1] / "recipes" / "vla" / f"{TASK}_act.yaml"
_STEP_LINE = re.compile(r"\bstep:(\d+)\b.*?\bloss:([0-9.eE+-]+)")
_TRIAL_LINE = re.compile(r"^trial (\d+)/(\d+) ")


class VLAStageError(RuntimeError):
    pass


def vla_available() -> str | None:
    """None when the VLA bridge is installed, else why the stage cannot run."""
    if importlib.util.find_spec("omniclone.vla") is None or importlib.util.find_spec("omniclone.commands.vla") is None:
        return "the VLA bridge (omniclone.vla, `omniclone vla-train` / `vla-serve`) is not in this installation"
    if not ACT_RECIPE.is_file():
        return f"the ACT recipe {ACT_RECIPE} is missing (run the demo from a clone of the repository)"
    return None


def offline_env(threads: int) -> dict[str, str]:
    """Nothing reaches the network (ACT trains from scratch); torch and BLAS get `threads` threads."""
    env = dict(os.environ)
    env.update(HF_HUB_OFFLINE="1", HF_DATASETS_OFFLINE="1", TRANSFORMERS_OFFLINE="1", WANDB_MODE="disabled",
               OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads), PYTHONUNBUFFERED="1")
    return env


def _omniclone(*args: str) -> list[str]:
    return [sys.executable, "-m", "omniclone.cli", *args]


def train_act(dataset: Path, out_dir: Path, *, steps: int, batch_size: int, threads: int | None = None,
              progress: Callable[[int, int], None] | None = None) -> dict:
    """`omniclone vla-train --recipe ACT_RECIPE` for `steps` steps; the checkpoint and the loss curve."""
    reason = vla_available()
    if reason:
        raise VLAStageError(reason)
    threads = threads or max(1, os.cpu_count() or 1)
    train_dir = out_dir / "train"
    if train_dir.exists():
        import shutil

        shutil.rmtree(out_dir)  # lerobot-train starts fresh runs only; this folder is the demo's own
    log_freq = max(1, steps // 50)
    cmd = _omniclone("vla-train", "--recipe", str(ACT_RECIPE), "--dataset", str(dataset), "--output", str(out_dir),
                     "--steps", str(steps), "--batch-size", str(batch_size), "--device", "cpu",
                     "--set", "train.num_workers=0", "--set", f"train.log_freq={log_freq}", "--set", f"train.save_freq={steps}")
    out_dir.mkdir(parents=True, exist_ok=True)
    log_path = out_dir / "vla-train.log"
    losses: list[tuple[int, float]] = []
    start = time.perf_counter()
    with log_path.open("w") as log, subprocess.Popen(cmd, env=offline_env(threads), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                                      text=True, bufsize=1) as proc:
        for line in proc.stdout:
            log.write(line)
            m = _STEP_LINE.search(line)
            if m:
                losses.append((int(m.group(1)), float(m.group(2))))
                if progress:
                    progress(int(m.group(1)), steps)
        code = proc.wait()
    wall = time.perf_counter() - start
    if code != 0:
        raise VLAStageError(f"omniclone vla-train failed (exit {code}); its log: {log_path}\n" + "".join(log_path.read_text().splitlines(True)[-15:]))
    model = train_dir / "checkpoints" / "last" / "pretrained_model"
    if not (model / "config.json").is_file():
        raise VLAStageError(f"omniclone vla-train wrote no checkpoint at {model}; its log: {log_path}")
    config = json.loads((model / "config.json").read_text())
    image = next((f["shape"] for f in config.get("input_features", {}).values() if f.get("type") == "VISUAL"), None)
    return {
        "command": _shown(cmd),
        "recipe": str(ACT_RECIPE),
        "policy": str(model),
        "type": config.get("type"),
        "chunk_size": config.get("chunk_size"),
        "dim_model": config.get("dim_model"),
        "image_shape": image,  # (C, H, W) the policy sees
        "steps": steps,
        "batch_size": batch_size,
        "threads": threads,
        "losses": losses,
        "first_loss": losses[0][1] if losses else None,
        "last_loss": losses[-1][1] if losses else None,
        "wall_s": wall,
        "s_per_step": wall / steps,
        "log": str(log_path),
    }


def evaluate_on_task(policy: Path, out_dir: Path, *, trials: int, max_seconds: float, chunk: int, exec_steps: int,
                     progress: Callable[[int, int], None] | None = None) -> dict:
    """`omniclone task eval TASK --policy P --trials N --max-seconds S --chunk C --exec E --out FILE`; its figures."""
    reason = vla_available()
    if reason:
        raise VLAStageError(reason)
    out_dir.mkdir(parents=True, exist_ok=True)
    result = out_dir / "eval.json"
    result.unlink(missing_ok=True)
    log_path = out_dir / "task-eval.log"
    cmd = _omniclone("task", "eval", TASK, "--policy", str(policy), "--trials", str(trials), "--max-seconds", f"{max_seconds:g}",
                     "--chunk", str(chunk), "--exec", str(exec_steps), "--out", str(result))
    start = time.perf_counter()
    # the control loop and the policy process share the cores: each torch gets one thread
    with log_path.open("w") as log, subprocess.Popen(cmd, env=offline_env(1), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                                      text=True, bufsize=1) as proc:
        for line in proc.stdout:
            log.write(line)
            m = _TRIAL_LINE.match(line)
            if m and progress:
                progress(int(m.group(1)), int(m.group(2)))
        code = proc.wait()
    wall = time.perf_counter() - start
    if code != 0:
        raise VLAStageError(f"omniclone task eval failed (exit {code}); its log: {log_path}\n" + "".join(log_path.read_text().splitlines(True)[-15:]))
    if not result.is_file():
        raise VLAStageError(f"omniclone task eval wrote no figures at {result}; its log: {log_path}")
    figures = json.loads(result.read_text())  # task eval's own summary: SR, time to success, failure reasons, per trial
    figures.update(command=_shown(cmd), wall_s=wall, log=str(log_path), out=str(result))
    return figures


def _shown(cmd: list[str]) -> str:
    """The command as a user types it."""
    return " ".join(cmd[1:]).replace("-m omniclone.cli", "omniclone")
