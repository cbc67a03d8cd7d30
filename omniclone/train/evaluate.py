"""Checkpoint to ONNX: the policy of an rsl_rl checkpoint (teacher actor or student) with its metadata.

(A quick closed-loop check of any tracker in G1Sim, scored as OmniBench scores it, is
`omniclone.bench.episode.track_clip`.)
"""

from __future__ import annotations

from pathlib import Path

from omniclone.controller.export import export_policy_onnx, policy_metadata
from omniclone.controller.observations import DEFAULT_FUTURE_OFFSETS, layout_for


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
    weights: str = "float32",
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
    return export_policy_onnx(model, out, meta, weights=weights)
