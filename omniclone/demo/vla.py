"""Stage 3: ACT post-trained from scratch on the recorded episodes (`omniclone vla-train`) and served in closed
loop on the simulated G1 (`omniclone vla-serve --chunk 16 --exec 8`), both as the user would run them.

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

ACT_RECIPE = Path(omniclone.__file__).resolve().parents[1] / "recipes" / "vla" / "act.yaml"
_STEP_LINE = re.compile(r"\bstep:(\d+)\b.*?\bloss:([0-9.eE+-]+)")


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
    """`omniclone vla-train --recipe recipes/vla/act.yaml` for `steps` steps; the checkpoint and the loss curve."""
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
    return {
        "command": " ".join(cmd[1:]).replace("-m omniclone.cli", "omniclone"),
        "policy": str(model),
        "type": config.get("type"),
        "chunk_size": config.get("chunk_size"),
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


def serve_policy(policy: Path, out_dir: Path, *, seconds: float, chunk: int, exec_steps: int, task: str) -> dict:
    """`omniclone vla-serve --policy P --chunk C --exec E --robot sim` for `seconds`; its status figures."""
    reason = vla_available()
    if reason:
        raise VLAStageError(reason)
    out_dir.mkdir(parents=True, exist_ok=True)
    log = out_dir / "serve.jsonl"
    summary = log.with_suffix(".summary.json")
    summary.unlink(missing_ok=True)
    cmd = _omniclone("vla-serve", "--policy", str(policy), "--chunk", str(chunk), "--exec", str(exec_steps), "--robot", "sim",
                     "--duration", f"{seconds:g}", "--task", task, "--log", str(log), "--quiet")
    start = time.perf_counter()
    # the control loop and the policy process share the cores: each torch gets one thread
    result = subprocess.run(cmd, env=offline_env(1), capture_output=True, text=True, timeout=max(300.0, 20 * seconds))
    wall = time.perf_counter() - start
    (out_dir / "vla-serve.log").write_text(result.stdout + result.stderr)
    if result.returncode != 0:
        raise VLAStageError(f"omniclone vla-serve failed (exit {result.returncode}): {result.stderr.strip()[-1500:]}")
    if not summary.is_file():
        raise VLAStageError(f"omniclone vla-serve wrote no summary at {summary}")
    report = json.loads(summary.read_text())
    figures = dict(report)  # vla-serve's own summary: ticks, deadline misses, chunks, latency, chunk age
    figures.update(
        command=" ".join(cmd[1:]).replace("-m omniclone.cli", "omniclone"),
        seconds=seconds,
        wall_s=wall,
        log=str(log),
        summary=str(summary),
    )
    return figures
