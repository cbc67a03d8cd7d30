"""DAgger distillation of a deployable student from any teacher, on the MuJoCo C back-end (CPU).

Each iteration rolls the env batch for `steps_per_env` policy steps. In each episode an env is
driven by the teacher with probability beta (1 at the start, decaying to 0 over `beta_iterations`)
and by the student otherwise; the teacher labels every visited state. The labelled samples go to
a FIFO buffer (the aggregated DAgger data set) and the student regresses the teacher's raw actions
(MSE) on mini-batches of it. The envs run in the teacher's actuation model and the student
inherits it in its ONNX metadata. A run directory holds `model_<it>.pt` checkpoints (network,
optimiser, counters; `--resume` continues from the latest), `student.onnx`, and
`progress.jsonl` (one JSON record per iteration).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from omniclone.controller.observations import DEFAULT_FUTURE_OFFSETS, build_observation, student_layout
from omniclone.embodiment.g1 import NUM_JOINTS
from omniclone.train.mujoco_env import MujocoEnvConfig, MujocoTrackingEnv
from omniclone.train.run_progress import RunProgress
from omniclone.train.teachers import build_teacher

CHECKPOINT_PREFIX = "model_"


@dataclass
class DistillConfig:
    """One distillation run (the recipe YAML's `distill:` section maps onto these fields)."""

    motion: str  # recipe YAML or motion file
    teacher: str  # teacher spec (omniclone.train.teachers)
    run_dir: str
    iterations: int = 600
    num_envs: int = 128
    threads: int = 2
    steps_per_env: int = 16
    buffer_samples: int = 250_000
    batch_size: int = 2048
    updates_per_iteration: int = 3
    learning_rate: float = 5e-4
    beta_iterations: int = 40
    drift_token: bool = True
    d_model: int = 192  # smaller than the paper's 512 so that learning keeps pace with 2 CPU cores
    ffn_dim: int = 384
    num_heads: int = 4
    num_layers: int = 1
    head_dims: tuple[int, ...] = (384, 256)
    future_offsets: tuple[int, ...] = DEFAULT_FUTURE_OFFSETS
    randomize: bool = True
    episode_length_s: float = 10.0
    save_interval: int = 25
    max_minutes: float = 0.0  # stop with a checkpoint after this much wall time (0: no limit)
    seed: int = 0
    env: dict = field(default_factory=dict)  # extra MujocoEnvConfig fields


def build_student(cfg: DistillConfig):
    """The student network: rsl_rl's model with a token transformer over the student layout."""
    from tensordict import TensorDict

    from omniclone.controller.models import TransformerModel

    layout = student_layout(tuple(cfg.future_offsets), drift=cfg.drift_token)
    obs = TensorDict({"student": torch.zeros(1, layout.size)}, batch_size=[1])
    model = TransformerModel(
        obs, {"student": ["student"]}, "student", NUM_JOINTS, token_sizes=layout.token_sizes, d_model=cfg.d_model,
        ffn_dim=cfg.ffn_dim, num_heads=cfg.num_heads, num_layers=cfg.num_layers, hidden_dims=tuple(cfg.head_dims),
        obs_normalization=True,
    )
    return model, layout


class _Buffer:
    """A FIFO of (observation, teacher action) pairs, float32."""

    def __init__(self, capacity: int, obs_dim: int) -> None:
        self.obs = torch.zeros(capacity, obs_dim)
        self.act = torch.zeros(capacity, NUM_JOINTS)
        self.capacity, self.size, self.head = capacity, 0, 0

    def add(self, obs: np.ndarray, act: np.ndarray) -> None:
        n = len(obs)
        idx = (self.head + np.arange(n)) % self.capacity
        self.obs[idx] = torch.from_numpy(obs.astype(np.float32))
        self.act[idx] = torch.from_numpy(act.astype(np.float32))
        self.head = int((self.head + n) % self.capacity)
        self.size = min(self.capacity, self.size + n)

    def sample(self, n: int, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        idx = torch.randint(0, self.size, (n,), generator=gen)
        return self.obs[idx], self.act[idx]


def latest_checkpoint(run_dir: Path) -> Path | None:
    found = sorted(run_dir.glob(f"{CHECKPOINT_PREFIX}*.pt"), key=lambda p: int(p.stem.removeprefix(CHECKPOINT_PREFIX)))
    return found[-1] if found else None


def distill(cfg: DistillConfig, clips: list, weights: np.ndarray | None = None, resume: bool = False, progress: bool = True) -> Path:
    """Run (or continue) a distillation; returns the exported student ONNX path."""
    from tensordict import TensorDict

    run_dir = Path(cfg.run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(cfg.seed)
    teacher = build_teacher(cfg.teacher, cfg.num_envs, run_dir)
    env_cfg = MujocoEnvConfig(num_envs=cfg.num_envs, threads=cfg.threads, future_offsets=tuple(cfg.future_offsets),
                              episode_length_s=cfg.episode_length_s, randomize=cfg.randomize, seed=cfg.seed, **cfg.env)
    model, layout = build_student(cfg)
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.learning_rate)
    state = {"iteration": 0, "samples": 0, "wall_s": 0.0}
    if resume:
        ckpt = latest_checkpoint(run_dir)
        if ckpt is None:
            raise FileNotFoundError(f"--resume: no {CHECKPOINT_PREFIX}*.pt in {run_dir}")
        saved = torch.load(ckpt, map_location="cpu", weights_only=False)
        model.load_state_dict(saved["model"])
        optimizer.load_state_dict(saved["optimizer"])
        state = saved["state"]
        env_cfg.seed = cfg.seed + state["iteration"]  # a fresh stream of episodes after a resume
    (run_dir / "config.json").write_text(json.dumps(asdict(cfg), indent=2, default=list))

    env = MujocoTrackingEnv(clips, env_cfg, actuation=teacher.actuation, weights=weights)
    rng = np.random.default_rng(env_cfg.seed)
    teacher_drives = np.ones(cfg.num_envs, dtype=bool)
    last_action = np.zeros((cfg.num_envs, NUM_JOINTS))

    def on_reset(envs: np.ndarray) -> None:
        teacher.reset(envs)
        last_action[envs] = 0.0
        teacher_drives[envs] = rng.random(len(envs)) < beta

    beta = max(0.0, 1.0 - state["iteration"] / max(1, cfg.beta_iterations))
    env.reset_hook = on_reset
    on_reset(np.arange(cfg.num_envs))
    buffer = _Buffer(cfg.buffer_samples, layout.size)
    gen = torch.Generator().manual_seed(cfg.seed + state["iteration"])
    run = RunProgress(run_dir, state, cfg.iterations, cfg.save_interval, cfg.max_minutes, "distill", progress)
    onnx_path = run_dir / "student.onnx"
    try:
        while run.running:
            it = state["iteration"]
            beta = max(0.0, 1.0 - it / max(1, cfg.beta_iterations))
            t0 = time.perf_counter()
            falls = ends = 0
            mpjpe = []
            fresh = []
            model.eval()
            for _ in range(cfg.steps_per_env):
                obs = build_observation(layout, env.robot_inputs(), env.reference_window(), last_action).astype(np.float32)
                label = teacher.act(env)
                with torch.no_grad():
                    student = model(TensorDict({"student": torch.from_numpy(obs)}, batch_size=[cfg.num_envs])).numpy().astype(np.float64)
                if teacher.actuation.action_clip is not None:
                    student = np.clip(student, -teacher.actuation.action_clip, teacher.actuation.action_clip)
                applied = np.where(teacher_drives[:, None], label, student)
                buffer.add(obs, label)
                fresh.append(obs)
                teacher.applied(applied)
                last_action[:] = applied
                result = env.step(applied)
                falls += int(result.fell.sum())
                ends += int(result.done.sum())
                mpjpe.append(float(result.mpjpe[~teacher_drives].mean()) if (~teacher_drives).any() else float(result.mpjpe.mean()))
            t1 = time.perf_counter()
            model.train()
            losses = []
            recent = torch.from_numpy(np.concatenate(fresh))
            model.update_normalization(TensorDict({"student": recent}, batch_size=[len(recent)]))
            for _ in range(cfg.updates_per_iteration):
                x, y = buffer.sample(cfg.batch_size, gen)
                pred = model(TensorDict({"student": x}, batch_size=[len(x)]))
                loss = torch.mean(torch.square(pred - y))
                optimizer.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
                optimizer.step()
                losses.append(float(loss.detach()))
            t2 = time.perf_counter()
            samples = cfg.num_envs * cfg.steps_per_env
            record = {
                "env_steps_per_s": samples / max(t1 - t0, 1e-9), "collect_s": t1 - t0, "learn_s": t2 - t1,
                "loss": float(np.mean(losses)), "beta": beta, "falls": falls, "episodes_ended": ends,
                "mpjpe_mm": 1000.0 * float(np.mean(mpjpe)),
            }
            postfix = dict(loss=f"{record['loss']:.4f}", mpjpe=f"{record['mpjpe_mm']:.0f}mm", falls=falls, sps=f"{record['env_steps_per_s']:.0f}")
            if run.end_iteration(samples, record, postfix):
                _save(run_dir, model, optimizer, state)
                onnx_path = export_student(model, layout, teacher, cfg, state, onnx_path)
    finally:
        run.close()
        env.close()
    return onnx_path


def _save(run_dir: Path, model, optimizer, state: dict) -> Path:
    path = run_dir / f"{CHECKPOINT_PREFIX}{state['iteration']}.pt"
    torch.save({"model": model.state_dict(), "optimizer": optimizer.state_dict(), "state": dict(state)}, path)
    return path


def export_student(model, layout, teacher, cfg: DistillConfig, state: dict, path: Path, weights: str = "float32") -> Path:
    """The student as ONNX, with its actuation (the teacher's) and its training budget in the metadata."""
    training = {
        "backend": "mujoco", "method": "dagger", "teacher": teacher.description, "iterations": state["iteration"],
        "samples": state["samples"], "wall_s": round(state["wall_s"], 1), "num_envs": cfg.num_envs,
        "motion": str(cfg.motion), "randomize": cfg.randomize,
    }
    return export_tracker(model, layout, teacher.actuation, training, cfg, path, weights)


def export_tracker(model, layout, actuation, training: dict, arch: DistillConfig, path: Path, weights: str = "float32") -> Path:
    """A student network as ONNX: its layout, actuation model, transformer sizes (`arch`) and `training` record in the metadata."""
    from omniclone.controller.export import export_policy_onnx, policy_metadata

    extra = {
        "training": training,
        "transformer": {"d_model": arch.d_model, "ffn_dim": arch.ffn_dim, "num_heads": arch.num_heads, "num_layers": arch.num_layers,
                        "head_dims": list(arch.head_dims)},
    }
    meta = policy_metadata(layout, "transformer", extra, actuation=actuation)
    model.eval()
    return export_policy_onnx(model, path, meta, weights=weights)
