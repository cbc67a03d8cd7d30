"""Isaac-GR00T's policy-server wire format (the `gr00t.policy.server_client` protocol), without GR00T.

Transport: ZeroMQ REQ/REP over TCP, one request in flight. Every message is msgpack (str keys,
bytes as bin): a request {"endpoint": name, "data": {...} (endpoints that take input),
"api_token": token (optional)}; a failed call answers {"error": message}, a wrong token
{"error": "Unauthorized: Invalid API token"}.

Two generations of it differ only in how arrays and modality configs travel (`WIRES`):
- "n1.6" (the N1.6 and N1.7 releases): an array is {"__ndarray_class__": True, "as_npy": <np.save
  bytes>} (loaded with allow_pickle=False); a modality config {"__ModalityConfig_class__": True,
  "as_json": {delta_indices, modality_keys, sin_cos_embedding_keys, mean_std_embedding_keys,
  action_configs}};
- "mnp" (Isaac-GR00T since commit 3df8b38, 2026-05-07): an array is msgpack_numpy's map with bin
  keys {b"nd": True, b"type": dtype.str, b"kind": b"", b"shape": [...], b"data": <raw C-order
  bytes>}; a modality config {"__ModalityConfig__": True, "as_json": {...the same fields}}.
`unpack` reads both (`unpack_detect` also tells which one a message used); `pack` writes one. A request that carries no array
(ping, get_modality_config, reset) reads the same in both, so a server learns its client's
generation from the first observation it gets and a client from the first modality config its
server returns; until then a modality config can carry both markers (each generation's decoder
finds its own). Object (pickle-bearing) and structured arrays are refused both ways.

Endpoints: `ping` -> {"status": "ok", ...}; `get_action` with data {"observation", "options"} ->
[action, info]; `reset` with data {"options"} -> info; `get_modality_config` -> {modality: config};
`kill` stops the server. Observations are nested by modality: video {key: (B, T, H, W, 3) uint8},
state {key: (B, T, D) float32}, language {key: [[text]] (B lists of T strings)}; actions are
{key: (B, T, D) float32}.
"""

from __future__ import annotations

import io
import json
from dataclasses import asdict, dataclass, fields
from typing import Any

import msgpack
import numpy as np

from omniclone.collect.layout import GR00T_TASK_KEY, GR00T_VIDEO_NAME, GROUPS
from omniclone.vla.groot_wires import AUTO, WIRE_MNP, WIRE_NPY, WIRES

NDARRAY_TAG: str = "__ndarray_class__"
MODALITY_TAG: str = "__ModalityConfig_class__"
MODALITY_TAG_MNP: str = "__ModalityConfig__"
_MNP_KEYS: tuple[str, ...] = ("nd", "type", "data")  # what every msgpack_numpy map holds (arrays add "kind", "shape")
ENDPOINTS: tuple[str, ...] = ("ping", "kill", "get_action", "reset", "get_modality_config")
LANGUAGE_KEY: str = f"annotation.{GR00T_TASK_KEY}"  # GR00T prefixes modality.json's annotation keys
UNAUTHORIZED_PREFIX: str = "Unauthorized"  # how every Isaac-GR00T server starts a refused token's error
UNAUTHORIZED: str = f"{UNAUTHORIZED_PREFIX}: Invalid API token"


def check_wire(wire: str, *, auto: bool = True) -> str:
    """`wire` if it names a generation (or "auto" where allowed), else a ValueError naming the choices."""
    choices = (AUTO, *WIRES) if auto else WIRES
    if wire not in choices:
        raise ValueError(f"GR00T wire {wire!r}: expected one of {', '.join(choices)}")
    return wire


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


def _plain_array(obj: np.ndarray) -> np.ndarray:
    if obj.dtype.kind in "OV":
        raise TypeError(f"cannot send a {obj.dtype} array over the GR00T protocol (object and structured arrays are refused)")
    return np.ascontiguousarray(obj)


def _encoder(wire: str, both_modality_tags: bool):
    check_wire(wire, auto=False)

    def encode(obj: Any) -> Any:
        if isinstance(obj, np.ndarray):
            arr = _plain_array(obj)
            if wire == WIRE_NPY:
                buffer = io.BytesIO()
                np.save(buffer, arr, allow_pickle=False)
                return {NDARRAY_TAG: True, "as_npy": buffer.getvalue()}
            return {b"nd": True, b"type": arr.dtype.str, b"kind": b"", b"shape": list(arr.shape), b"data": arr.tobytes()}
        if isinstance(obj, ModalitySpec):
            tags = (MODALITY_TAG, MODALITY_TAG_MNP) if both_modality_tags else (MODALITY_TAG if wire == WIRE_NPY else MODALITY_TAG_MNP,)
            return {**{tag: True for tag in tags}, "as_json": asdict(obj)}
        if isinstance(obj, np.generic):
            return obj.item()
        raise TypeError(f"cannot send a {type(obj).__name__} over the GR00T protocol")

    return encode


def _field(obj: dict, key: str) -> Any:
    """A value of a msgpack_numpy map: bin keys (b"nd") as it writes them, str keys from older packers."""
    return obj[key.encode()] if key.encode() in obj else obj[key]


def _decode_mnp(obj: dict) -> Any:
    kind = obj.get(b"kind", obj.get("kind", b""))
    if kind in (b"O", "O", b"V", "V"):
        raise ProtocolError("refusing an object or structured msgpack_numpy array (it would need pickle)")
    try:
        dtype = np.dtype(_field(obj, "type"))
        data = _field(obj, "data")
        if _field(obj, "nd") is not True:  # a numpy scalar
            return np.frombuffer(data, dtype=dtype)[0].item()
        shape = tuple(int(n) for n in _field(obj, "shape"))
        return np.frombuffer(data, dtype=dtype).reshape(shape).copy()
    except (KeyError, ValueError, TypeError, IndexError) as exc:
        raise ProtocolError(f"malformed msgpack_numpy array payload: {exc}") from None


def _decode_modality(obj: dict) -> ModalitySpec:
    payload = obj.get("as_json")
    if isinstance(payload, (bytes, str)):  # some releases sent the fields as a JSON string
        try:
            payload = json.loads(payload)
        except ValueError:
            payload = None
    if not isinstance(payload, dict):
        raise ProtocolError("malformed modality config payload")
    known = {f.name for f in fields(ModalitySpec)}
    try:
        return ModalitySpec(**{k: v for k, v in payload.items() if k in known})
    except TypeError as exc:
        raise ProtocolError(f"malformed modality config: {exc}") from None


class _Decoder:
    """msgpack object hook reading both generations; `seen` collects the generations of the tagged values met."""

    def __init__(self) -> None:
        self.seen: set[str] = set()

    def __call__(self, obj: dict) -> Any:
        if NDARRAY_TAG in obj:
            self.seen.add(WIRE_NPY)
            try:
                return np.load(io.BytesIO(obj["as_npy"]), allow_pickle=False)
            except (KeyError, ValueError, TypeError, OSError) as exc:
                raise ProtocolError(f"malformed array payload: {exc}") from None
        if all(key.encode() in obj or key in obj for key in _MNP_KEYS):
            self.seen.add(WIRE_MNP)
            return _decode_mnp(obj)
        npy, mnp = MODALITY_TAG in obj, MODALITY_TAG_MNP in obj
        if npy or mnp:
            if npy != mnp:  # a config carrying both markers tells nothing
                self.seen.add(WIRE_NPY if npy else WIRE_MNP)
            return _decode_modality(obj)
        return obj


def pack(message: Any, wire: str = WIRE_NPY, *, both_modality_tags: bool = False) -> bytes:
    """One message in generation `wire`; `both_modality_tags`: modality configs readable by either generation."""
    return msgpack.packb(message, default=_encoder(wire, both_modality_tags), use_bin_type=True)


def unpack_detect(data: bytes) -> tuple[Any, str | None]:
    """A message of either generation, and the generation its arrays and modality configs use (None: none told)."""
    decoder = _Decoder()
    try:
        message = msgpack.unpackb(data, object_hook=decoder, raw=False, strict_map_key=False)
    except ProtocolError:
        raise
    except (ValueError, TypeError, msgpack.UnpackException) as exc:
        raise ProtocolError(f"not a msgpack message: {exc}") from None
    if len(decoder.seen) > 1:
        raise ProtocolError(f"a message mixing both GR00T wire generations ({', '.join(sorted(decoder.seen))})")
    return message, next(iter(decoder.seen), None)


def unpack(data: bytes) -> Any:
    return unpack_detect(data)[0]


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


def isaac_gr00t_config_source(chunk: int = 16) -> str:
    """Isaac-GR00T's `--modality-config-path` file for omniclone_g1 data (N1.6 and later): the modality config an
    omniclone policy server reports (`omniclone_modality(chunk)`), every action group absolute joint space, registered
    as the NEW_EMBODIMENT tag; its keys are the groups of the dataset's `meta/modality.json`."""
    modality = omniclone_modality(chunk)

    def entry(name: str) -> str:
        spec = modality[name]
        extra = f", action_configs=[_ABSOLUTE] * {len(spec.modality_keys)}" if name == "action" else ""
        indices = f"list(range({chunk}))" if name == "action" else repr(spec.delta_indices)
        return f'    "{name}": ModalityConfig(delta_indices={indices}, modality_keys={spec.modality_keys!r}{extra}),'

    return "\n".join([
        f'"""omniclone_g1 for Isaac-GR00T post-training: {chunk}-step chunks of the whole-body command, absolute joint space.',
        "",
        "Written by `omniclone dataset export --format groot`; pass it as --modality-config-path with --embodiment-tag NEW_EMBODIMENT.",
        '"""',
        "",
        "from gr00t.configs.data.embodiment_configs import register_modality_config",
        "from gr00t.data.embodiment_tags import EmbodimentTag",
        "from gr00t.data.types import ActionConfig, ActionFormat, ActionRepresentation, ActionType, ModalityConfig",
        "",
        "_ABSOLUTE = ActionConfig(rep=ActionRepresentation.ABSOLUTE, type=ActionType.NON_EEF, format=ActionFormat.DEFAULT)",
        "",
        "omniclone_g1_config = {",
        *(entry(name) for name in modality),
        "}",
        "",
        "register_modality_config(omniclone_g1_config, embodiment_tag=EmbodimentTag.NEW_EMBODIMENT)",
        "",
    ])
