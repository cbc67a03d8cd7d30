"""PPO fine-tuning of a distilled student on the MuJoCo C back-end (CPU): improve on the teacher with the task's rewards.

The actor is the student itself (its transformer gives the mean raw action; a learned per-joint
log-std explores around it), started from a DAgger checkpoint (`train.distill`), with its input
normalisation frozen so the starting policy is exactly the distilled one. The critic is an MLP on
the privileged teacher observation (`controller.observations.teacher_layout`), fitted alone for
`critic_warmup` iterations before the actor moves, so the first policy gradients come from a
value function that already knows the student. Rewards, terminations and domain randomisation
are the task's (`train.mujoco_rewards`, `train.mujoco_env`); time-outs bootstrap from the value.
An optional distillation regulariser (`distill_coef` > 0) adds the MSE between the actor's mean and the
teacher's action at every visited state to the actor's loss, its weight falling linearly to 0 over
`distill_iterations`: PPO starts near what the teacher does (e.g. push recovery) and is let go gradually.
A run directory holds `model_<it>.pt` (actor, critic, log-std, optimisers, counters; `resume`
continues from the latest), `student.onnx` and `progress.jsonl`.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from omniclone.controller.observations import build_observation, teacher_layout
from omniclone.embodiment.g1 import NUM_JOINTS
from omniclone.train.distill import CHECKPOINT_PREFIX, DistillConfig, build_student, export_tracker, latest_checkpoint
from omniclone.train.mujoco_env import MujocoEnvConfig, MujocoTrackingEnv
from omniclone.train.run_progress import RunProgress


@dataclass
class FinetuneConfig:
    """One PPO fine-tuning run (the recipe's `training:` section with `stage: finetune`)."""

    motion: str  # recipe YAML or motion file
    init: str  # the distillation run (its folder, or one of its model_*.pt checkpoints)
    run_dir: str
    iterations: int = 400
    num_envs: int = 128
    threads: int = 2
    steps_per_env: int = 24
    gamma: float = 0.99
    lam: float = 0.95
    clip: float = 0.2
    epochs: int = 4
    minibatches: int = 4
    actor_lr: float = 1e-6  # the start: adapted each update towards desired_kl (rsl_rl's schedule)
    critic_lr: float = 5e-4
    init_std: float = 0.15  # exploration noise, raw action units (x the action scale in rad)
    min_std: float = 0.01
    entropy_coef: float = 0.0
    value_coef: float = 1.0
    desired_kl: float = 0.01  # KL per sample each minibatch step aims at (the actor's step size follows it)
    max_grad_norm: float = 1.0
    critic_warmup: int = 20
    critic_dims: tuple[int, ...] = (512, 256, 128)
    randomize: bool = True
    episode_length_s: float = 10.0
    save_interval: int = 20
    max_minutes: float = 0.0  # stop with a checkpoint after this much wall time (0: no limit)
    seed: int = 0
    distill_coef: float = 0.0  # weight of the distillation regulariser when the actor starts moving (0: off)
    distill_iterations: int = 200  # actor iterations over which that weight falls linearly to 0
    teacher: str = ""  # the regulariser's teacher spec (train.teachers); empty: the one the student was distilled from
    env: dict = field(default_factory=dict)  # extra MujocoEnvConfig fields


def distill_weight(cfg: FinetuneConfig, iteration: int) -> float:
    """The distillation regulariser's weight at `iteration`: `distill_coef` when the actor starts (after the critic
    warm-up), falling linearly to 0 over `distill_iterations`."""
    if cfg.distill_coef <= 0:
        return 0.0
    done = max(0, iteration - cfg.critic_warmup)
    return cfg.distill_coef * max(0.0, 1.0 - done / max(1, cfg.distill_iterations))


def resolve_init(init: str | Path) -> tuple[Path, DistillConfig]:
    """The checkpoint to start from and the distillation settings it was trained with (its run's config.json)."""
    p = Path(init)
    ckpt = latest_checkpoint(p) if p.is_dir() else p
    if ckpt is None or not ckpt.is_file():
        raise FileNotFoundError(f"init {init}: no {CHECKPOINT_PREFIX}*.pt checkpoint there")
    config = ckpt.parent / "config.json"
    if not config.is_file():
        raise FileNotFoundError(f"init {init}: {config} is missing (the distillation run's settings)")
    raw = json.loads(config.read_text())
    raw["head_dims"] = tuple(raw.get("head_dims", ()))
    raw["future_offsets"] = tuple(raw.get("future_offsets", ()))
    known = {f for f in DistillConfig.__dataclass_fields__}
    return ckpt, DistillConfig(**{k: v for k, v in raw.items() if k in known})


def _distilled(ckpt: Path):
    """The actuation model the student was distilled in and its training record (its run's exported ONNX metadata)."""
    from omniclone.controller.export import read_metadata
    from omniclone.controller.onnx_policy import OnnxPolicy

    onnx = ckpt.parent / "student.onnx"
    if not onnx.is_file():
        raise FileNotFoundError(f"{onnx} is missing: the distillation run's student carries its actuation model")
    return OnnxPolicy(onnx, threads=1).actuation, dict(read_metadata(onnx).get("training", {}))


def build_critic(obs_dim: int, dims: tuple[int, ...]):
    from tensordict import TensorDict
    from rsl_rl.models import MLPModel

    obs = TensorDict({"critic": torch.zeros(1, obs_dim)}, batch_size=[1])
    return MLPModel(obs, {"critic": ["critic"]}, "critic", 1, hidden_dims=tuple(dims), activation="elu", obs_normalization=True)


def gaussian_log_prob(action: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """Sum over joints of the diagonal Gaussian's log density."""
    return (-0.5 * ((action - mean) / log_std.exp()) ** 2 - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)


def gae(rewards: torch.Tensor, values: torch.Tensor, dones: torch.Tensor, last_value: torch.Tensor, gamma: float, lam: float
        ) -> tuple[torch.Tensor, torch.Tensor]:
    """Advantages and returns (T, B) by generalised advantage estimation; `dones` cut the trace after a step."""
    adv = torch.zeros_like(rewards)
    running = torch.zeros_like(last_value)
    for t in reversed(range(rewards.shape[0])):
        next_value = last_value if t == rewards.shape[0] - 1 else values[t + 1]
        alive = 1.0 - dones[t]
        delta = rewards[t] + gamma * next_value * alive - values[t]
        running = delta + gamma * lam * alive * running
        adv[t] = running
    return adv, adv + values


def finetune(cfg: FinetuneConfig, clips: list, weights: np.ndarray | None = None, resume: bool = False, progress: bool = True) -> Path:
    """Run (or continue) PPO fine-tuning; returns the exported student ONNX path."""
    from tensordict import TensorDict

    run_dir = Path(cfg.run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(cfg.seed)
    ckpt, arch = resolve_init(cfg.init)
    actuation, distilled = _distilled(ckpt)
    actor, layout = build_student(arch)
    actor.load_state_dict(torch.load(ckpt, map_location="cpu", weights_only=False)["model"])
    critic_layout = teacher_layout(tuple(arch.future_offsets))
    critic = build_critic(critic_layout.size, cfg.critic_dims)
    log_std = torch.nn.Parameter(torch.full((NUM_JOINTS,), math.log(cfg.init_std)))
    actor_opt = torch.optim.Adam([*actor.parameters(), log_std], lr=cfg.actor_lr)
    critic_opt = torch.optim.Adam(critic.parameters(), lr=cfg.critic_lr)
    state = {"iteration": 0, "samples": 0, "wall_s": 0.0, "init": str(ckpt), "distilled": distilled}
    if resume:
        saved_path = latest_checkpoint(run_dir)
        if saved_path is None:
            raise FileNotFoundError(f"--resume: no {CHECKPOINT_PREFIX}*.pt in {run_dir}")
        saved = torch.load(saved_path, map_location="cpu", weights_only=False)
        actor.load_state_dict(saved["model"])
        critic.load_state_dict(saved["critic"])
        with torch.no_grad():
            log_std.copy_(saved["log_std"])
        actor_opt.load_state_dict(saved["actor_optimizer"])
        critic_opt.load_state_dict(saved["critic_optimizer"])
        state = {"distilled": distilled, **saved["state"]}
    (run_dir / "config.json").write_text(json.dumps({**asdict(cfg), "init_checkpoint": str(ckpt), "student": asdict(arch)}, indent=2, default=list))

    env_cfg = MujocoEnvConfig(num_envs=cfg.num_envs, threads=cfg.threads, future_offsets=tuple(arch.future_offsets),
                              episode_length_s=cfg.episode_length_s, randomize=cfg.randomize, rewards=True,
                              seed=cfg.seed + state["iteration"], **cfg.env)
    teacher = None
    if cfg.distill_coef > 0:
        from omniclone.train.teachers import build_teacher

        teacher = build_teacher(cfg.teacher or arch.teacher, cfg.num_envs, run_dir)
        if not teacher.actuation.same_as(actuation):
            raise ValueError(f"distillation regulariser: teacher {cfg.teacher or arch.teacher!r} acts in another actuation model "
                             f"than the student ({ckpt}); use the teacher the student was distilled from")
    env = MujocoTrackingEnv(clips, env_cfg, actuation=actuation, weights=weights)
    b, steps = cfg.num_envs, cfg.steps_per_env
    last_action = np.zeros((b, NUM_JOINTS))
    episode_return = np.zeros(b)
    finished_returns: list[float] = []

    def on_reset(envs: np.ndarray) -> None:
        last_action[envs] = 0.0
        if teacher is not None:
            teacher.reset(envs)

    env.reset_hook = on_reset
    gen = torch.Generator().manual_seed(cfg.seed + 7919 * state["iteration"])
    clip_value = actuation.action_clip
    td = lambda key, x: TensorDict({key: x}, batch_size=[len(x)])  # noqa: E731
    run = RunProgress(run_dir, state, cfg.iterations, cfg.save_interval, cfg.max_minutes, "ppo", progress)
    onnx_path = run_dir / "student.onnx"
    try:
        while run.running:
            it = state["iteration"]
            warmup = it < cfg.critic_warmup
            w_distill = distill_weight(cfg, it)
            t0 = time.perf_counter()
            obs_a = torch.zeros(steps, b, layout.size)
            obs_c = torch.zeros(steps, b, critic_layout.size)
            acts = torch.zeros(steps, b, NUM_JOINTS)
            logps = torch.zeros(steps, b)
            values = torch.zeros(steps, b)
            rewards = torch.zeros(steps, b)
            dones = torch.zeros(steps, b)
            labels = torch.zeros(steps, b, NUM_JOINTS) if teacher is not None else None
            terms: dict[str, float] = {}
            falls = ends = 0
            mpjpe = []
            actor.eval()
            for t in range(steps):
                robot, ref = env.robot_inputs(), env.reference_window()
                oa = torch.from_numpy(build_observation(layout, robot, ref, last_action).astype(np.float32))
                oc = torch.from_numpy(build_observation(critic_layout, robot, ref, last_action).astype(np.float32))
                with torch.no_grad():
                    mean = actor(td("student", oa))
                    value = critic(td("critic", oc)).squeeze(-1)
                    action = mean + log_std.exp() * torch.randn(mean.shape, generator=gen)
                    logp = gaussian_log_prob(action, mean, log_std)
                applied = action.numpy().astype(np.float64)
                if clip_value is not None:
                    applied = np.clip(applied, -clip_value, clip_value)
                last_action[:] = applied
                if teacher is not None:
                    labels[t] = torch.from_numpy(teacher.act(env).astype(np.float32))  # what the teacher does in this state
                    teacher.applied(applied)
                result = env.step(applied)
                r = torch.from_numpy(result.reward.astype(np.float32))
                r = r + cfg.gamma * value * torch.from_numpy(result.time_out.astype(np.float32))  # a time-out is not a failure
                obs_a[t], obs_c[t], acts[t], logps[t], values[t], rewards[t] = oa, oc, action, logp, value, r
                dones[t] = torch.from_numpy(result.done.astype(np.float32))
                episode_return += result.reward
                finished_returns.extend(episode_return[result.done].tolist())
                episode_return[result.done] = 0.0
                for name, v in result.terms.items():
                    terms[name] = terms.get(name, 0.0) + float(v.mean()) / steps
                falls += int(result.fell.sum())
                ends += int(result.done.sum())
                mpjpe.append(float(result.mpjpe.mean()))
            with torch.no_grad():
                robot, ref = env.robot_inputs(), env.reference_window()
                oc = torch.from_numpy(build_observation(critic_layout, robot, ref, last_action).astype(np.float32))
                last_value = critic(td("critic", oc)).squeeze(-1)
            adv, returns = gae(rewards, values, dones, last_value, cfg.gamma, cfg.lam)
            t1 = time.perf_counter()

            critic.update_normalization(td("critic", obs_c.reshape(-1, critic_layout.size)))
            flat = lambda x: x.reshape(steps * b, *x.shape[2:])  # noqa: E731
            fo_a, fo_c, fa, flp, fv, fadv, fret = map(flat, (obs_a, obs_c, acts, logps, values, adv, returns))
            flabels = flat(labels) if labels is not None else None
            fadv = (fadv - fadv.mean()) / (fadv.std() + 1e-8)
            n = steps * b
            mb = n // cfg.minibatches
            stats = {"value_loss": [], "surrogate": [], "kl": [], "clip_fraction": [], "distill_loss": []}
            actor.train()
            for _ in range(cfg.epochs):
                perm = torch.randperm(n, generator=gen)
                for k in range(cfg.minibatches):
                    idx = perm[k * mb:(k + 1) * mb]
                    v = critic(td("critic", fo_c[idx])).squeeze(-1)
                    v_clipped = fv[idx] + (v - fv[idx]).clamp(-cfg.clip, cfg.clip)
                    value_loss = torch.max((v - fret[idx]) ** 2, (v_clipped - fret[idx]) ** 2).mean()
                    critic_opt.zero_grad()
                    (cfg.value_coef * value_loss).backward()
                    torch.nn.utils.clip_grad_norm_(critic.parameters(), cfg.max_grad_norm)
                    critic_opt.step()
                    stats["value_loss"].append(float(value_loss.detach()))
                    if warmup:
                        continue
                    mean = actor(td("student", fo_a[idx]))
                    logp = gaussian_log_prob(fa[idx], mean, log_std)
                    ratio = torch.exp(logp - flp[idx])
                    surrogate = -torch.min(ratio * fadv[idx], ratio.clamp(1 - cfg.clip, 1 + cfg.clip) * fadv[idx]).mean()
                    entropy = (log_std + 0.5 * math.log(2 * math.pi * math.e)).sum()
                    loss = surrogate - cfg.entropy_coef * entropy
                    if flabels is not None:
                        distill_loss = ((mean - flabels[idx]) ** 2).mean()
                        stats["distill_loss"].append(float(distill_loss.detach()))
                        loss = loss + w_distill * distill_loss
                    actor_opt.zero_grad()
                    loss.backward()
                    torch.nn.utils.clip_grad_norm_([*actor.parameters(), log_std], cfg.max_grad_norm)
                    actor_opt.step()
                    with torch.no_grad():
                        log_std.clamp_(min=math.log(cfg.min_std))
                        kl = float((flp[idx] - logp).mean())
                    stats["surrogate"].append(float(surrogate.detach()))
                    stats["kl"].append(kl)
                    stats["clip_fraction"].append(float(((ratio - 1).abs() > cfg.clip).float().mean()))
                    lr = actor_opt.param_groups[0]["lr"]
                    lr = max(1e-7, lr / 1.5) if kl > 2 * cfg.desired_kl else min(1e-3, lr * 1.5) if kl < cfg.desired_kl / 2 else lr
                    for group in actor_opt.param_groups:
                        group["lr"] = lr
            t2 = time.perf_counter()
            recent = finished_returns[-200:]
            record = {
                "env_steps_per_s": n / max(t1 - t0, 1e-9), "collect_s": t1 - t0, "learn_s": t2 - t1, "warmup": warmup,
                "reward_per_step": float(rewards.mean()), "episode_return": float(np.mean(recent)) if recent else None,
                "falls": falls, "episodes_ended": ends, "mpjpe_mm": 1000.0 * float(np.mean(mpjpe)),
                "std": float(log_std.detach().exp().mean()), "actor_lr": actor_opt.param_groups[0]["lr"], **{k: (float(np.mean(v)) if v else None) for k, v in stats.items()},
                "distill_weight": w_distill if teacher is not None else None,
                "distill_loss_first": stats["distill_loss"][0] if stats["distill_loss"] else None,
                "distill_loss_last": stats["distill_loss"][-1] if stats["distill_loss"] else None,
                "terms": terms,
            }
            postfix = dict(r=f"{record['reward_per_step']:.3f}", mpjpe=f"{record['mpjpe_mm']:.0f}mm", falls=falls,
                           kl=f"{record['kl'] or 0:.4f}", sps=f"{record['env_steps_per_s']:.0f}")
            if run.end_iteration(n, record, postfix):
                _save(run_dir, actor, critic, log_std, actor_opt, critic_opt, state)
                onnx_path = _export(actor, layout, actuation, cfg, arch, state, onnx_path, teacher)
    finally:
        run.close()
        env.close()
    return onnx_path


def _save(run_dir: Path, actor, critic, log_std, actor_opt, critic_opt, state: dict) -> Path:
    path = run_dir / f"{CHECKPOINT_PREFIX}{state['iteration']}.pt"
    torch.save({"model": actor.state_dict(), "critic": critic.state_dict(), "log_std": log_std.detach().clone(),
                "actor_optimizer": actor_opt.state_dict(), "critic_optimizer": critic_opt.state_dict(), "state": dict(state)}, path)
    return path


def _export(actor, layout, actuation, cfg: FinetuneConfig, arch: DistillConfig, state: dict, path: Path, teacher=None) -> Path:
    distilled = state.get("distilled", {})
    training = {
        "backend": "mujoco", "method": "dagger+ppo", "teacher": distilled.get("teacher", arch.teacher), "init": state["init"],
        "iterations": state["iteration"], "samples": state["samples"], "wall_s": round(state["wall_s"], 1),
        "num_envs": cfg.num_envs, "motion": str(cfg.motion), "randomize": cfg.randomize, "distillation": distilled,
    }
    if teacher is not None:
        training["distill_regulariser"] = {"coef": cfg.distill_coef, "iterations": cfg.distill_iterations, "teacher": teacher.description}
    return export_tracker(actor, layout, actuation, training, arch, path)
