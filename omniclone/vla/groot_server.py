"""A GR00T-protocol policy server: any `ChunkPolicy` (e.g. a LeRobot checkpoint) behind Isaac-GR00T's wire format.

`GR00TPolicyServer` answers the five endpoints on a ZeroMQ REP socket, checks the optional API token
on every request, and never dies on a bad message (it answers {"error": ...} as Isaac-GR00T's server
does). It binds to loopback unless told otherwise. It reads both wire generations
(`groot_protocol.WIRES`) and answers each request in its client's: the one of the request's own
arrays, else the last one a client used (N1.6 before any), with modality configs marked for both
until a forced `wire` says otherwise. `ChunkPolicyService` turns a `ChunkPolicy`
into the GR00T policy interface with the omniclone_g1 modality config (`groot_protocol.omniclone_modality`),
validating observations the way GR00T's strict policies do.
"""

from __future__ import annotations

import logging
import threading
from typing import Any, Protocol

import numpy as np

from omniclone.collect.layout import GROUPS
from omniclone.vla.action_space import group_names
from omniclone.vla.groot_protocol import (
    AUTO,
    UNAUTHORIZED,
    WIRE_NPY,
    ModalitySpec,
    ProtocolError,
    check_observation,
    check_wire,
    omniclone_modality,
    pack,
    unpack_detect,
)
from omniclone.vla.policy import ChunkPolicy, PolicyObservation

logger = logging.getLogger(__name__)

LOOPBACK: str = "127.0.0.1"


class ServedPolicy(Protocol):
    """The policy interface of Isaac-GR00T's `BasePolicy`, as far as its server uses it."""

    def get_action(self, observation: dict, options: dict | None = None) -> tuple[dict, dict]: ...

    def reset(self, options: dict | None = None) -> dict: ...

    def get_modality_config(self) -> dict[str, ModalitySpec]: ...


class ChunkPolicyService:
    """A `ChunkPolicy` served with the omniclone_g1 modality config (batch size 1 per call row)."""

    def __init__(self, policy: ChunkPolicy) -> None:
        missing = [n for n in group_names(GROUPS) if n not in policy.action_names]
        if missing:
            raise ValueError(f"{policy.description}: a served policy must predict the whole omniclone_g1 command; missing {missing[:4]}")
        self.policy = policy
        self.offsets = tuple(policy.observation_offsets)
        self.modality = omniclone_modality(policy.chunk_size, self.offsets, video=policy.needs_image)
        self._columns = [policy.action_names.index(n) for n in group_names(GROUPS)]

    def get_modality_config(self) -> dict[str, ModalitySpec]:
        return self.modality

    def reset(self, options: dict | None = None) -> dict:
        self.policy.reset()
        return {}

    def get_action(self, observation: dict, options: dict | None = None) -> tuple[dict, dict]:
        batch = check_observation(observation, self.modality)
        language_key = self.modality["language"].modality_keys[0]
        video_key = self.modality["video"].modality_keys[0] if "video" in self.modality else None
        chunks = []
        for b in range(batch):
            states = np.concatenate([observation["state"][g][b] for g in GROUPS], axis=-1).astype(np.float64)  # (T, 47)
            images = None if video_key is None else list(observation["video"][video_key][b])
            obs = PolicyObservation(0, 0.0, list(states), images, observation["language"][language_key][b][0])
            chunks.append(np.asarray(self.policy.predict_chunk(obs))[:, self._columns])
        stacked = np.stack(chunks).astype(np.float32)  # (B, T, 47)
        return {g: np.ascontiguousarray(stacked[:, :, slice(*GROUPS[g])]) for g in GROUPS}, {}


class GR00TPolicyServer:
    """ZeroMQ REP server for one `ServedPolicy`; `port=0` picks a free port (see `.port`)."""

    def __init__(self, policy: ServedPolicy, host: str = LOOPBACK, port: int = 0, *, api_token: str | None = None,
                 wire: str = AUTO) -> None:
        import zmq

        self._zmq = zmq
        self.policy = policy
        self.api_token = api_token
        self.forced_wire = None if check_wire(wire) == AUTO else wire
        self.client_wire: str | None = None  # the generation of the last request that carried arrays
        # The process-wide context: a private one would be terminated by the garbage collector in
        # whatever thread drops the last reference (the 50 Hz loop, say), blocking it while any socket lives.
        self.context = zmq.Context.instance()
        self.socket = self.context.socket(zmq.REP)
        self.socket.setsockopt(zmq.LINGER, 0)
        endpoint = f"tcp://{host}:{port}" if port else f"tcp://{host}:*"
        try:
            self.socket.bind(endpoint)
        except Exception:
            self.socket.close(linger=0)
            raise
        self.host = host
        self.port = int(self.socket.getsockopt_string(zmq.LAST_ENDPOINT).rsplit(":", 1)[1])
        self.running = False
        self.requests = 0
        self.errors = 0
        self.rejected = 0
        self._thread: threading.Thread | None = None
        self._handlers = {
            "ping": (lambda: {"status": "ok", "message": "Server is running"}, False),
            "kill": (self._kill, False),
            "get_action": (self.policy.get_action, True),
            "reset": (self.policy.reset, True),
            "get_modality_config": (self.policy.get_modality_config, False),
        }

    @property
    def url(self) -> str:
        return f"zmq://{self.host}:{self.port}"

    def _kill(self) -> dict:
        self.running = False
        return {"status": "ok", "message": "Server stopping"}

    def _pack(self, reply: Any, request_wire: str | None) -> bytes:
        if self.forced_wire:
            return pack(reply, self.forced_wire)
        return pack(reply, request_wire or self.client_wire or WIRE_NPY, both_modality_tags=True)

    def handle(self, message: bytes) -> bytes:
        """One request -> one reply (never raises)."""
        self.requests += 1
        wire = None
        try:
            request, wire = unpack_detect(message)
            if wire is not None:
                self.client_wire = wire
            if not isinstance(request, dict):
                raise ProtocolError(f"request must be a map, got {type(request).__name__}")
            if self.api_token is not None and request.get("api_token") != self.api_token:
                self.rejected += 1
                return self._pack({"error": UNAUTHORIZED}, wire)
            endpoint = request.get("endpoint", "get_action")
            if endpoint not in self._handlers:
                raise ProtocolError(f"Unknown endpoint: {endpoint}")
            handler, takes_input = self._handlers[endpoint]
            data = request.get("data", {}) or {}
            if takes_input and not isinstance(data, dict):
                raise ProtocolError("request data must be a map of keyword arguments")
            result = handler(**data) if takes_input else handler()
            return self._pack(result, wire)
        except Exception as exc:  # noqa: BLE001 - any failure is the client's answer, never the server's end
            self.errors += 1
            logger.info("GR00T server: request failed: %s", exc)
            return self._pack({"error": str(exc)}, wire)

    def serve(self, stop: threading.Event | None = None, poll_ms: int = 100) -> None:
        """Answer requests until `kill`, `stop` or `close`."""
        zmq = self._zmq
        self.running = True
        while self.running and not (stop is not None and stop.is_set()):
            try:
                if not self.socket.poll(poll_ms, zmq.POLLIN):
                    continue
                message = self.socket.recv()
            except zmq.ZMQError:
                break  # socket closed
            reply = self.handle(message)
            try:
                self.socket.send(reply)
            except zmq.ZMQError:
                break
        self.running = False

    def start(self) -> "GR00TPolicyServer":
        """Serve from a background thread."""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.serve, args=(self._stop,), name="groot-policy-server", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout=5.0)
            self._thread = None
        self.socket.close(linger=0)

    def __enter__(self) -> "GR00TPolicyServer":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
