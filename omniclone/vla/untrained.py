"""An untrained ACT checkpoint with omniclone_g1's features: to time a deployment before any training.

Its inference costs exactly what a trained ACT of the same size costs, so `vla-serve` and the
benchmarks can measure the closed loop's timing with it; its chunks are the standing command plus
small noise (the action statistics are centred on the default pose with a 0.01 spread).
"""

from __future__ import annotations

import json
from pathlib import Path

from omniclone.collect.layout import ACTION_NAMES, STATE_NAMES, VIDEO_KEY, default_command
from omniclone.embodiment import head as H
from omniclone.vla.lerobot_policy import ACTION_KEY, FEATURES_FILE, STATE_KEY


def untrained_act_checkpoint(path: str | Path, *, chunk_size: int = 100, state_names: tuple[str, ...] = STATE_NAMES,
                             action_names: tuple[str, ...] = ACTION_NAMES,
                             image_shape: tuple[int, int] = (H.HEAD_CAMERA_HEIGHT, H.HEAD_CAMERA_WIDTH), seed: int = 0) -> Path:
    """Write a freshly initialised ACT (saved like lerobot-train saves one, plus omniclone_features.json) to `path`."""
    import torch
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.policies.act.configuration_act import ACTConfig
    from lerobot.policies.act.modeling_act import ACTPolicy
    from lerobot.policies.factory import make_pre_post_processors

    path = Path(path)
    torch.manual_seed(seed)
    cfg = ACTConfig(
        chunk_size=chunk_size, n_action_steps=min(8, chunk_size), pretrained_backbone_weights=None, device="cpu",
        input_features={STATE_KEY: PolicyFeature(FeatureType.STATE, (len(state_names),)),
                        VIDEO_KEY: PolicyFeature(FeatureType.VISUAL, (3, *image_shape))},
        output_features={ACTION_KEY: PolicyFeature(FeatureType.ACTION, (len(action_names),))},
    )
    stand = dict(zip(ACTION_NAMES, default_command().to_vector().tolist(), strict=True))
    stats = {
        STATE_KEY: {"mean": torch.tensor([stand[n] for n in state_names]), "std": torch.full((len(state_names),), 0.1)},
        ACTION_KEY: {"mean": torch.tensor([stand[n] for n in action_names]), "std": torch.full((len(action_names),), 0.01)},
        VIDEO_KEY: {"mean": torch.full((3, 1, 1), 0.5), "std": torch.full((3, 1, 1), 0.25)},
    }
    policy = ACTPolicy(cfg)
    pre, post = make_pre_post_processors(cfg, dataset_stats=stats)
    policy.save_pretrained(path)
    pre.save_pretrained(path)
    post.save_pretrained(path)
    (path / FEATURES_FILE).write_text(json.dumps({STATE_KEY: list(state_names), ACTION_KEY: list(action_names)}, indent=2))
    return path
