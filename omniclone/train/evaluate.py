"""Checkpoint to ONNX, and a quick closed-loop check of a tracker in G1Sim (the MuJoCo C runtime).

`evaluate_in_g1sim` runs a `Controller` on one clip from a given frame at 50 Hz and reports how
long the robot kept up (a fall: torso height off the reference's by more than 0.25 m, or mean
key-body error above 0.5 m, the OmniBench conventions) and the MPJPE over the tracked bodies,
global and root-relative (reference re-anchored to the robot's root position and heading).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from omniclone import rotations as rot
from omniclone.controller.base import Controller
from omniclone.controller.export import export_policy_onnx, policy_metadata
from omniclone.controller.observations import DEFAULT_FUTURE_OFFSETS, layout_for
from omniclone.embodiment.bodies import ANCHOR_INDEX, TRACKED_BODY_INDICES
from omniclone.motion.clip import MotionClip

FALL_HEIGHT_ERROR_M = 0.25
FAIL_MEAN_ERROR_M = 0.5


def build_policy_model(stage: str, architecture: str = "transformer", future_offsets: tuple[int, ...] = DEFAULT_FUTURE_OFFSETS):
    """A freshly initialised policy network (teacher actor or student) as the training configs build it."""
    from dataclasses import asdict

    import torch
    from rsl_rl.utils import resolve_callable
    from tensordict import TensorDict

    from omniclone.train.rl_cfg import model_cfg, strip_unset_model_options

    layout = layout_for(stage, tuple(future_offsets))
    cfg = asdict(model_cfg(stage, architecture, tuple(future_offsets), stochastic=True))
    strip_unset_model_options(cfg)
    cls = resolve_callable(cfg.pop("class_name"))
    obs = TensorDict({stage: torch.zeros(1, layout.size)}, batch_size=[1])
    model = cls(obs, {stage: [stage]}, stage, 29, **cfg)
    model.eval()
    return model


def export_checkpoint_onnx(
    checkpoint: str | Path,
    out: str | Path,
    stage: str | None = None,
    architecture: str = "transformer",
    future_offsets: tuple[int, ...] = DEFAULT_FUTURE_OFFSETS,
    fp16_weights: bool = False,
    extra_metadata: dict | None = None,
) -> Path:
    """Export the policy of an rsl_rl checkpoint (teacher actor or student) to ONNX with metadata."""
    import torch

    saved = torch.load(str(checkpoint), map_location="cpu", weights_only=False)
    if stage is None:
        stage = "student" if "student_state_dict" in saved else "teacher"
    key = "student_state_dict" if stage == "student" else "actor_state_dict"
    if key not in saved:
        raise ValueError(f"{checkpoint}: no {key} (is it a {stage} checkpoint?)")
    model = build_policy_model(stage, architecture, future_offsets)
    model.load_state_dict(saved[key])
    extra = {"iteration": int(saved.get("iter", 0)), "checkpoint": Path(checkpoint).name, **(extra_metadata or {})}
    meta = policy_metadata(layout_for(stage, tuple(future_offsets)), architecture, extra)
    return export_policy_onnx(model, out, meta, fp16_weights=fp16_weights)


@dataclass
class TrackingResult:
    seconds: float  # time tracked before failing (or the whole window)
    failed: bool
    mpjpe_mm: float  # global, mean over tracked bodies and frames (first frame excluded)
    mpjpe_root_relative_mm: float
    frames: int


def _root_relative(ref_bodies: np.ndarray, ref_root: np.ndarray, ref_quat: np.ndarray, robot_root: np.ndarray, robot_quat: np.ndarray) -> np.ndarray:
    """Reference body positions moved onto the robot's root position and heading."""
    dyaw = rot.quat_yaw(robot_quat) - rot.quat_yaw(ref_quat)
    q = rot.yaw_to_quat(np.array(dyaw))
    rel = ref_bodies - ref_root
    out = rot.quat_apply(np.broadcast_to(q, rel.shape[:-1] + (4,)), rel) + robot_root
    out[:, 2] = ref_bodies[:, 2] - ref_root[2] + robot_root[2]
    return out


def evaluate_in_g1sim(controller: Controller, clip: MotionClip, seconds: float | None = None, start_frame: int = 0) -> TrackingResult:
    """Track `clip` (at 50 Hz) from `start_frame` in G1Sim with `controller`; stop at the first failure."""
    from omniclone.sim import G1Sim, G1SimConfig

    clip = clip.resample(50.0)
    last = clip.num_frames - 1
    steps = last - start_frame if seconds is None else min(int(round(seconds * 50.0)), last - start_frame)
    horizon = int(getattr(controller, "horizon", 0))
    frames = [clip.frame(i) for i in range(clip.num_frames)]
    window = lambda i: [frames[min(i + k, last)] for k in range(horizon + 1)]  # noqa: E731
    sim = G1Sim(G1SimConfig(with_head=False))
    state = sim.reset(frames[start_frame])
    controller.reset(state, window(start_frame))
    errs, errs_rel = [], []
    failed = False
    done = 0
    for step in range(steps):
        i = start_frame + step
        sim.step(controller.act(state, window(i)).joint_targets)
        state = sim.state()
        ref = frames[i + 1]
        done = step + 1
        robot = state.body_pos[TRACKED_BODY_INDICES]
        ref_b = ref.body_pos[TRACKED_BODY_INDICES]
        e = np.linalg.norm(robot - ref_b, axis=1).mean()
        rel = _root_relative(ref_b, ref.root_pos, ref.root_quat, state.root_pos, state.root_quat)
        errs.append(e)
        errs_rel.append(np.linalg.norm(robot - rel, axis=1).mean())
        if abs(state.body_pos[ANCHOR_INDEX, 2] - ref.body_pos[ANCHOR_INDEX, 2]) > FALL_HEIGHT_ERROR_M or e > FAIL_MEAN_ERROR_M:
            failed = True
            break
    sim.close()
    return TrackingResult(
        seconds=done / 50.0,
        failed=failed,
        mpjpe_mm=1000.0 * float(np.mean(errs)) if errs else 0.0,
        mpjpe_root_relative_mm=1000.0 * float(np.mean(errs_rel)) if errs_rel else 0.0,
        frames=done,
    )
