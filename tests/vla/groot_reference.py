"""An independent GR00T peer for the wire tests: both Isaac-GR00T wire generations, rewritten here from their
published format description (not from omniclone's codec and not copied from Isaac-GR00T).

Each generation's decoder knows only its own markers, as Isaac-GR00T's do: a peer of the other generation's arrays
stays a plain dict, which is how a mismatch shows in the real thing.
- N1.6 / N1.7: array {"__ndarray_class__": True, "as_npy": np.save bytes}; config {"__ModalityConfig_class__": True, "as_json": fields}.
- current: array {b"nd": True, b"type": dtype.str, b"kind": b"", b"shape": shape, b"data": raw bytes} (msgpack_numpy);
  config {"__ModalityConfig__": True, "as_json": fields}.
"""

from __future__ import annotations

import io
import threading
from dataclasses import dataclass, field

import msgpack
import numpy as np
import zmq

N16, CURRENT = "n1.6", "mnp"


@dataclass
class RefModalityConfig:
    delta_indices: list
    modality_keys: list
    sin_cos_embedding_keys: list | None = None
    mean_std_embedding_keys: list | None = None
    action_configs: list | None = None


def _fields(cfg: RefModalityConfig) -> dict:
    return {"delta_indices": cfg.delta_indices, "modality_keys": cfg.modality_keys, "sin_cos_embedding_keys": cfg.sin_cos_embedding_keys,
            "mean_std_embedding_keys": cfg.mean_std_embedding_keys, "action_configs": cfg.action_configs}


def encoder(generation: str):
    def encode(obj):
        if isinstance(obj, np.ndarray):
            if generation == N16:
                buf = io.BytesIO()
                np.save(buf, obj, allow_pickle=False)
                return {"__ndarray_class__": True, "as_npy": buf.getvalue()}
            return {b"nd": True, b"type": obj.dtype.str, b"kind": b"", b"shape": obj.shape, b"data": obj.tobytes()}
        if isinstance(obj, RefModalityConfig):
            marker = "__ModalityConfig_class__" if generation == N16 else "__ModalityConfig__"
            return {marker: True, "as_json": _fields(obj)}
        return obj

    return encode


def decoder(generation: str):
    def decode(obj):
        if generation == N16:
            if "__ModalityConfig_class__" in obj:
                return RefModalityConfig(**obj["as_json"])
            if "__ndarray_class__" in obj:
                return np.load(io.BytesIO(obj["as_npy"]), allow_pickle=False)
            return obj
        if b"nd" in obj and obj[b"nd"] is True:
            return np.ndarray(buffer=obj[b"data"], dtype=np.dtype(obj[b"type"]), shape=obj[b"shape"])
        if "__ModalityConfig__" in obj:
            return RefModalityConfig(**obj["as_json"])
        return obj

    return decode


def dumps(message, generation: str) -> bytes:
    return msgpack.packb(message, default=encoder(generation))


def loads(data: bytes, generation: str):
    return msgpack.unpackb(data, object_hook=decoder(generation), raw=False)


@dataclass
class RefServer:
    """A policy server of one generation: fixed modality config, actions of given widths, Isaac-GR00T's error replies."""

    generation: str
    modality: dict
    widths: dict  # action key -> width
    api_token: str | None = None
    fail: dict = field(default_factory=dict)  # endpoint -> error text it answers with
    requests: list = field(default_factory=list)

    def __post_init__(self) -> None:
        self.socket = zmq.Context.instance().socket(zmq.REP)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.port = self.socket.bind_to_random_port("tcp://127.0.0.1")
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)

    def _answer(self, request):
        if self.api_token is not None and request.get("api_token") != self.api_token:
            return {"error": "Unauthorized: Invalid API token"}
        endpoint = request.get("endpoint", "get_action")
        if endpoint in self.fail:
            return {"error": self.fail[endpoint]}
        if endpoint == "ping":
            return {"status": "ok", "message": "Server is running"}
        if endpoint == "get_modality_config":
            return self.modality
        if endpoint == "reset":
            return {}
        if endpoint == "get_action":
            observation = request["data"]["observation"]
            for key, value in observation.get("video", {}).items():
                if not isinstance(value, np.ndarray):  # what Isaac-GR00T's policy says of a foreign array
                    return {"error": f"Video key '{key}' must be a numpy array. Got {type(value)}"}
            for key, value in observation["state"].items():
                if not isinstance(value, np.ndarray):
                    return {"error": f"State key '{key}' must be a numpy array. Got {type(value)}"}
            steps = len(self.modality["action"].delta_indices)
            return [{k: np.full((1, steps, w), 0.01 * (i + 1), np.float32) for i, (k, w) in enumerate(self.widths.items())}, {}]
        return {"error": f"Unknown endpoint: {endpoint}"}

    def _serve(self) -> None:
        while not self._stop.is_set():
            if not self.socket.poll(50, zmq.POLLIN):
                continue
            request = loads(self.socket.recv(), self.generation)
            self.requests.append(request)
            self.socket.send(dumps(self._answer(request), self.generation))

    @property
    def url(self) -> str:
        return f"zmq://127.0.0.1:{self.port}"

    def __enter__(self) -> "RefServer":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(5)
        self.socket.close(linger=0)


class RefClient:
    """A policy client of one generation (Isaac-GR00T's PolicyClient calls, nothing more)."""

    def __init__(self, generation: str, port: int, api_token: str | None = None) -> None:
        self.generation, self.api_token = generation, api_token
        self.socket = zmq.Context.instance().socket(zmq.REQ)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.setsockopt(zmq.RCVTIMEO, 5000)
        self.socket.connect(f"tcp://127.0.0.1:{port}")

    def call(self, endpoint: str, data: dict | None = None, requires_input: bool = True):
        request = {"endpoint": endpoint}
        if requires_input:
            request["data"] = data
        if self.api_token:
            request["api_token"] = self.api_token
        self.socket.send(dumps(request, self.generation))
        reply = loads(self.socket.recv(), self.generation)
        if isinstance(reply, dict) and "error" in reply:
            raise RuntimeError(f"Server error: {reply['error']}")
        return reply

    def close(self) -> None:
        self.socket.close(linger=0)
