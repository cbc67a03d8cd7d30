"""Back-end: any LeRobot policy checkpoint directory (ACT, diffusion, SmolVLA, pi0/pi0.5, GR00T, ...).

Loaded the way LeRobot's own tools load one: the config and weights with the policy class the
factory names (`get_policy_class(config.type).from_pretrained`), the saved pre/post-processor
pipelines with `make_pre_post_processors(pretrained_path=...)` (normalisation statistics, tokenizer,
device). Each request runs preprocessor -> `predict_action_chunk` -> postprocessor on the whole
chunk. Which of our state and action columns the policy was trained on is read from the
checkpoint: `omniclone_features.json` (written by `omniclone vla-train`), else the training
dataset's `meta/info.json` named in `train_config.json`, else the full 47-value layout.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from omniclone.collect.layout import ACTION_NAMES, STATE_DIM, STATE_NAMES, VIDEO_KEY
from omniclone.vla.policy import PolicyError, PolicyObservation

logger = logging.getLogger(__name__)

FEATURES_FILE: str = "omniclone_features.json"  # {"observation.state": [names], "action": [names]}
STATE_KEY: str = "observation.state"
ACTION_KEY: str = "action"
ROBOT_TYPE: str = "omniclone_g1"


def checkpoint_feature_names(path: Path) -> dict[str, list[str]] | None:
    """The state and action column names a checkpoint was trained on, when the checkpoint says."""
    sidecar = path / FEATURES_FILE
    if sidecar.is_file():
        return json.loads(sidecar.read_text())
    train_config = path / "train_config.json"
    if train_config.is_file():
        try:
            root = json.loads(train_config.read_text()).get("dataset", {}).get("root")
            info = json.loads((Path(root) / "meta" / "info.json").read_text()) if root else None
        except (OSError, ValueError):
            info = None
        if info is not None:
            features = info.get("features", {})
            names = {key: features.get(key, {}).get("names") for key in (STATE_KEY, ACTION_KEY)}
            if all(isinstance(v, list) for v in names.values()):
                return names
    return None


def _names_or_default(names: list[str] | None, dim: int, default: tuple[str, ...], what: str, path: Path) -> list[str]:
    if names is not None:
        if len(names) != dim:
            raise PolicyError(f"{path}: the policy's {what} has {dim} values but its feature names list {len(names)}")
        return list(names)
    if dim == len(default):
        return list(default)
    raise PolicyError(
        f"{path}: the policy's {what} has {dim} values and the checkpoint does not name them "
        f"(no {FEATURES_FILE}, no readable training dataset); omniclone_g1 datasets have {len(default)}"
    )


class LeRobotChunkPolicy:
    """A LeRobot checkpoint served as a `ChunkPolicy`."""

    def __init__(self, path: str | Path, device: str = "cpu", *, threads: int | None = None, warm_up: bool = True) -> None:
        path = Path(path).expanduser()
        if not (path / "config.json").is_file():
            raise PolicyError(f"{path}: not a LeRobot policy checkpoint (no config.json); expected e.g. outputs/train/.../checkpoints/last/pretrained_model")
        import torch
        from lerobot.configs.policies import PreTrainedConfig
        from lerobot.policies.factory import get_policy_class, make_pre_post_processors

        if threads is not None:
            torch.set_num_threads(max(1, int(threads)))
        self._torch = torch
        self.path = path
        try:
            cfg = PreTrainedConfig.from_pretrained(path)
            cfg.pretrained_path = path
            cfg.device = device
            policy = get_policy_class(cfg.type).from_pretrained(path, config=cfg)
            self.preprocessor, self.postprocessor = make_pre_post_processors(
                cfg,
                pretrained_path=str(path),
                preprocessor_overrides={"device_processor": {"device": device}},
                postprocessor_overrides={"device_processor": {"device": "cpu"}},
            )
        except (OSError, ValueError, KeyError, ImportError) as exc:
            raise PolicyError(f"{path}: could not load the LeRobot policy: {exc}") from exc
        policy.eval()
        self.policy = policy
        self.config = cfg
        self.device = device
        inputs = cfg.input_features
        if STATE_KEY not in inputs:
            raise PolicyError(f"{path}: the policy takes no {STATE_KEY}; omniclone_g1 serves its 47-value state")
        names = checkpoint_feature_names(path) or {}
        state_names = _names_or_default(names.get(STATE_KEY), int(inputs[STATE_KEY].shape[0]), STATE_NAMES, STATE_KEY, path)
        unknown = [n for n in state_names if n not in STATE_NAMES]
        if unknown:
            raise PolicyError(f"{path}: state names {unknown[:4]} are not part of omniclone_g1's observation.state")
        self._state_columns = np.array([STATE_NAMES.index(n) for n in state_names])
        action_dim = int(cfg.output_features[ACTION_KEY].shape[0])
        self.action_names = tuple(_names_or_default(names.get(ACTION_KEY), action_dim, ACTION_NAMES, ACTION_KEY, path))
        image_keys = list(cfg.image_features)
        extra = [k for k in image_keys if k != VIDEO_KEY]
        if extra:
            raise PolicyError(f"{path}: the policy expects camera(s) {extra}; omniclone_g1 has one, {VIDEO_KEY}")
        self._image_shape = tuple(cfg.image_features[VIDEO_KEY].shape) if image_keys else None  # (3, H, W)
        self.needs_image = self._image_shape is not None
        n_obs = int(getattr(cfg, "n_obs_steps", 1) or 1)
        self.observation_offsets = tuple(range(1 - n_obs, 1))
        self.description = f"LeRobot {cfg.type} from {path}"
        self.chunk_size = int(getattr(cfg, "chunk_size", 0) or getattr(cfg, "n_action_steps", 0) or 0)
        if warm_up:
            # One prediction on a blank observation: finds the chunk length the policy really returns
            # and pays its first-call costs before the robot moves.
            blank = PolicyObservation(0, 0.0, [np.zeros(STATE_DIM)] * n_obs, None, "")
            if self.needs_image:
                _, h, w = self._image_shape
                blank.images = [np.full((h, w, 3), 128, np.uint8)] * n_obs
            self.chunk_size = int(self.predict_chunk(blank).shape[0])

    def _batch(self, obs: PolicyObservation) -> dict:
        torch = self._torch
        history = len(obs.states)
        state = torch.from_numpy(obs.state_array()[:, self._state_columns])
        batch = {STATE_KEY: state[0] if history == 1 else state[None]}
        if self.needs_image:
            images = obs.image_array()
            _, h, w = self._image_shape
            if images.shape[1:3] != (h, w):
                import cv2

                images = np.stack([cv2.resize(im, (w, h), interpolation=cv2.INTER_AREA) for im in images])
            t = torch.from_numpy(images).permute(0, 3, 1, 2).float().div_(255.0)
            batch[VIDEO_KEY] = t[0] if history == 1 else t[None]
        batch["task"] = obs.task
        batch["robot_type"] = ROBOT_TYPE
        return batch

    def predict_chunk(self, observation: PolicyObservation) -> np.ndarray:
        torch = self._torch
        with torch.inference_mode():
            batch = self.preprocessor(self._batch(observation))
            actions = self.policy.predict_action_chunk(batch)
            if actions.ndim == 2:
                actions = actions[None]
            actions = self.postprocessor(actions)
        return actions[0].detach().cpu().numpy().astype(np.float64)

    def reset(self) -> None:
        self.policy.reset()
        self.preprocessor.reset()
        self.postprocessor.reset()

    def close(self) -> None:
        pass
