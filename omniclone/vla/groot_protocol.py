"""Isaac-GR00T's policy-server wire format (the `gr00t.policy.server_client` protocol), without GR00T.

Transport: ZeroMQ REQ/REP over TCP, one request in flight. Every message is msgpack:
- request: {"endpoint": name, "data": {...} (endpoints that take input), "api_token": token (optional)};
- numpy arrays anywhere inside travel as {"__ndarray_class__": True, "as_npy": <np.save bytes>}
  (loaded with allow_pickle=False);
- modality configs as {"__ModalityConfig_class__": True, "as_json": {delta_indices, modality_keys,
  sin_cos_embedding_keys, mean_std_embedding_keys, action_configs}};
- a failed call answers {"error": message}; a wrong token answers {"error": "Unauthorized: ..."}.

Endpoints: `ping` -> {"status": "ok", ...}; `get_action` with data {"observation", "options"} ->
[action, info]; `reset` with data {"options"} -> info; `get_modality_config` -> {modality: config};
`kill` stops the server. Observations are nested by modality: video {key: (B, T, H, W, 3) uint8},
state {key: (B, T, D) float32}, language {key: [[text]] (B lists of T strings)}; actions are
{key: (B, T, D) float32}.
"""

from __future__ import annotations

import io
from dataclasses import asdict, dataclass
from typing import Any

import msgpack
import numpy as np

from omniclone.collect.layout import GR00T_TASK_KEY, GR00T_VIDEO_NAME, GROUPS

NDARRAY_TAG: str = "__ndarray_class__"
MODALITY_TAG: str = "__ModalityConfig_class__"
ENDPOINTS: tuple[str, ...] = ("ping", "kill", "get_action", "reset", "get_modality_config")
LANGUAGE_KEY: str = f"annotation.{GR00T_TASK_KEY}"  # GR00T prefixes modality.json's annotation keys
UNAUTHORIZED: str = "Unauthorized: Invalid API token"


class ProtocolError(ValueError):
    """A message that does not follow the protocol."""


@dataclass
class ModalitySpec:
    """GR00T's `ModalityConfig`: which keys a modality has and which time offsets (steps) it samples."""

    delta_indices: list[int]
    modality_keys: list[str]
    sin_cos_embedding_keys: list[str] | None = None
    mean_std_embedding_keys: list[str] | None = None
    action_configs: list[dict] | None = None  # {"rep": "ABSOLUTE", "type": "NON_EEF", "format": "DEFAULT", "state_key": None}

    def __post_init__(self) -> None:
        if not isinstance(self.delta_indices, list) or not all(isinstance(i, int) for i in self.delta_indices):
            raise ProtocolError(f"modality config: delta_indices must be a list of integers, got {self.delta_indices!r}")
        if not isinstance(self.modality_keys, list) or not self.modality_keys or not all(isinstance(k, str) for k in self.modality_keys):
            raise ProtocolError(f"modality config: modality_keys must be a non-empty list of strings, got {self.modality_keys!r}")


def _encode(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        buffer = io.BytesIO()
        np.save(buffer, obj, allow_pickle=False)
        return {NDARRAY_TAG: True, "as_npy": buffer.getvalue()}
    if isinstance(obj, ModalitySpec):
        return {MODALITY_TAG: True, "as_json": asdict(obj)}
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot send a {type(obj).__name__} over the GR00T protocol")


def _decode(obj: dict) -> Any:
    if NDARRAY_TAG in obj:
        try:
            return np.load(io.BytesIO(obj["as_npy"]), allow_pickle=False)
        except (KeyError, ValueError, TypeError, OSError) as exc:
            raise ProtocolError(f"malformed array payload: {exc}") from None
    if MODALITY_TAG in obj:
        fields = obj.get("as_json")
        if not isinstance(fields, dict):
            raise ProtocolError("malformed modality config payload")
        try:
            return ModalitySpec(**fields)
        except TypeError as exc:
            raise ProtocolError(f"malformed modality config: {exc}") from None
    return obj


def pack(message: Any) -> bytes:
    return msgpack.packb(message, default=_encode, use_bin_type=True)


def unpack(data: bytes) -> Any:
    try:
        return msgpack.unpackb(data, object_hook=_decode, raw=False, strict_map_key=False)
    except ProtocolError:
        raise
    except (ValueError, TypeError, msgpack.UnpackException) as exc:
        raise ProtocolError(f"not a msgpack message: {exc}") from None


def omniclone_modality(chunk: int = 16, history: tuple[int, ...] = (0,), *, video: bool = True) -> dict[str, ModalitySpec]:
    """The modality config of an omniclone_g1 policy (the groups of `meta/modality.json`), as a GR00T server reports it.

    A policy that takes no image (state only) has no "video" entry.
    """
    groups = list(GROUPS)
    return {
        **({"video": ModalitySpec(list(history), [GR00T_VIDEO_NAME])} if video else {}),
        "state": ModalitySpec(list(history), groups),
        "action": ModalitySpec(
            list(range(chunk)),
            groups,
            action_configs=[{"rep": "ABSOLUTE", "type": "NON_EEF", "format": "DEFAULT", "state_key": None} for _ in groups],
        ),
        "language": ModalitySpec([0], [LANGUAGE_KEY]),
    }


def check_observation(observation: Any, modality: dict[str, ModalitySpec]) -> int:
    """Validate a nested GR00T observation against a modality config (as GR00T's strict policies do); returns B."""
    if not isinstance(observation, dict):
        raise ProtocolError(f"observation must be a dict of modalities, got {type(observation).__name__}")
    batch = None
    for name, dtype, ndim in (("video", np.uint8, 5), ("state", np.float32, 3)):
        if name not in modality:
            continue
        group = observation.get(name)
        if not isinstance(group, dict):
            raise ProtocolError(f"observation[{name!r}] must be a dict")
        horizon = len(modality[name].delta_indices)
        for key in modality[name].modality_keys:
            arr = group.get(key)
            if not isinstance(arr, np.ndarray):
                raise ProtocolError(f"observation[{name!r}][{key!r}] must be a numpy array, got {type(arr).__name__}")
            if arr.dtype != dtype or arr.ndim != ndim:
                raise ProtocolError(f"observation[{name!r}][{key!r}]: expected {np.dtype(dtype).name} with {ndim} dims, got {arr.dtype} {arr.shape}")
            if arr.shape[1] != horizon or (name == "video" and arr.shape[-1] != 3):
                raise ProtocolError(f"observation[{name!r}][{key!r}]: shape {arr.shape} does not match horizon {horizon}")
            if batch is None:
                batch = arr.shape[0]
            elif arr.shape[0] != batch:
                raise ProtocolError(f"observation[{name!r}][{key!r}]: batch {arr.shape[0]}, expected {batch}")
    language = observation.get("language")
    if not isinstance(language, dict):
        raise ProtocolError("observation['language'] must be a dict")
    for key in modality["language"].modality_keys:
        texts = language.get(key)
        if not (isinstance(texts, list) and len(texts) == batch and all(isinstance(t, list) and len(t) == 1 and isinstance(t[0], str) for t in texts)):
            raise ProtocolError(f"observation['language'][{key!r}] must be {batch} lists of one string each")
    return int(batch)
