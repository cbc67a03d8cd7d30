"""Back-end: a remote GR00T policy server (Isaac-GR00T's `run_gr00t_server`, or `omniclone vla-policy-server`).

`GR00TClient` speaks the protocol of `groot_protocol` over a ZeroMQ REQ socket with a receive
timeout (a REQ socket that timed out is replaced: ZeroMQ's REQ state machine cannot send again
before it has received). `GR00TRemotePolicy` maps our observation onto the modality config the
server reports: its one video key gets the head camera, each state key must be a body-part group
of `meta/modality.json` (`collect.layout.GROUPS`), the first language key gets the task; the
returned action groups become chunk columns (layout groups, or GR00T's G1 base commands
`base_height_command`, `navigate_command`).

The wire generation (`groot_protocol.WIRES`) is the one the server's first modality config uses,
unless given. A modality config carries no group widths, so on connect the client asks for one
chunk from a neutral observation (standing still, a black image) and compares each action group's
width with the robot's; a difference is one line naming the group and both widths. Failures say
what happened: a refused token, an error the server reported, or silence (the only timeout).
"""

from __future__ import annotations

import logging
from typing import Any
from urllib.parse import urlparse

import numpy as np

from omniclone.collect.layout import GROUPS, default_command
from omniclone.embodiment.head import HEAD_CAMERA_HEIGHT, HEAD_CAMERA_WIDTH
from omniclone.vla.action_space import BASE_GROUPS, group_names
from omniclone.vla.groot_protocol import AUTO, UNAUTHORIZED_PREFIX, WIRE_NPY, ModalitySpec, ProtocolError, check_wire, pack, unpack_detect
from omniclone.vla.policy import PolicyError, PolicyObservation

logger = logging.getLogger(__name__)

DEFAULT_PORT: int = 5555  # Isaac-GR00T's server default
DEFAULT_TIMEOUT_S: float = 15.0  # Isaac-GR00T's client default (15000 ms)


def parse_endpoint(url: str) -> tuple[str, int]:
    """(host, port) of zmq://HOST:PORT (or tcp://HOST:PORT)."""
    parsed = urlparse(url)
    if parsed.scheme not in ("zmq", "tcp") or not parsed.hostname:
        raise PolicyError(f"policy server address {url!r}: expected zmq://HOST:PORT")
    try:
        port = parsed.port or DEFAULT_PORT
    except ValueError:
        raise PolicyError(f"policy server address {url!r}: the port must be a number from 1 to 65535") from None
    return parsed.hostname, port


class ServerTimeout(PolicyError):
    """The server sent no reply in time (the only failure reported as a timeout)."""


class Unauthorized(PolicyError):
    """The server refused the API token."""


class ServerError(PolicyError):
    """The server answered with an error."""


class GR00TClient:
    """Calls the endpoints of a GR00T policy server."""

    def __init__(self, host: str, port: int, *, timeout_s: float = DEFAULT_TIMEOUT_S, api_token: str | None = None,
                 wire: str = AUTO) -> None:
        import zmq

        self._zmq = zmq
        self.host, self.port = host, int(port)
        self.timeout_ms = max(1, int(timeout_s * 1000))
        self.api_token = api_token
        self.forced_wire = None if check_wire(wire) == AUTO else wire
        self.detected_wire: str | None = None  # the generation of the first tagged value the server sent
        # The process-wide context: a private one would be terminated by the garbage collector in
        # whatever thread drops the last reference (the 50 Hz loop, say), blocking it while any socket lives.
        self.context = zmq.Context.instance()
        self.socket = None
        self.timeouts = 0
        self._connect()

    @property
    def address(self) -> str:
        return f"zmq://{self.host}:{self.port}"

    @property
    def wire(self) -> str:
        """The generation requests are written in: the forced one, else the detected one, else N1.6."""
        return self.forced_wire or self.detected_wire or WIRE_NPY

    def _connect(self) -> None:
        zmq = self._zmq
        if self.socket is not None:
            self.socket.close(linger=0)
        self.socket = self.context.socket(zmq.REQ)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.setsockopt(zmq.RCVTIMEO, self.timeout_ms)
        self.socket.setsockopt(zmq.SNDTIMEO, self.timeout_ms)
        self.socket.connect(f"tcp://{self.host}:{self.port}")

    def call(self, endpoint: str, data: dict | None = None, *, requires_input: bool = True) -> Any:
        request: dict[str, Any] = {"endpoint": endpoint}
        if requires_input:
            request["data"] = data if data is not None else {}
        if self.api_token:
            request["api_token"] = self.api_token
        zmq = self._zmq
        try:
            self.socket.send(pack(request, self.wire))
            message = self.socket.recv()
        except zmq.Again:
            self.timeouts += 1
            self._connect()
            raise ServerTimeout(f"{self.address}: no reply to {endpoint!r} within {self.timeout_ms} ms") from None
        except zmq.ZMQError as exc:
            self._connect()
            raise PolicyError(f"{self.address}: {endpoint!r} failed: {exc}") from None
        if message == b"ERROR":
            raise ServerError(f"{self.address}: server error on {endpoint!r} (it answered ERROR)")
        try:
            response, wire = unpack_detect(message)
        except ProtocolError as exc:
            raise PolicyError(f"{self.address}: unreadable reply to {endpoint!r}: {exc}") from None
        if wire is not None and self.detected_wire is None:
            self.detected_wire = wire
            if self.forced_wire and wire != self.forced_wire:
                logger.warning("%s answers in GR00T wire %s, but %s was asked for", self.address, wire, self.forced_wire)
        if isinstance(response, dict) and "error" in response:
            error = str(response["error"])
            if error.startswith(UNAUTHORIZED_PREFIX):
                raise Unauthorized(f"{self.address}: wrong or missing API token (the server refused {endpoint!r}: {error})")
            raise ServerError(f"{self.address}: server error on {endpoint!r}: {error}")
        return response

    def ping(self) -> bool:
        try:
            reply = self.call("ping", requires_input=False)
        except PolicyError:
            return False
        return isinstance(reply, dict) and reply.get("status") == "ok"

    def get_modality_config(self) -> dict[str, ModalitySpec]:
        reply = self.call("get_modality_config", requires_input=False)
        if not isinstance(reply, dict) or not reply or not all(isinstance(v, ModalitySpec) for v in reply.values()):
            raise PolicyError(f"{self.address}: get_modality_config returned no modality configs")
        return reply

    def get_action(self, observation: dict, options: dict | None = None) -> tuple[dict, dict]:
        reply = self.call("get_action", {"observation": observation, "options": options})
        if not (isinstance(reply, (list, tuple)) and len(reply) == 2 and isinstance(reply[0], dict)):
            raise PolicyError(f"{self.address}: get_action must return [action, info], got {type(reply).__name__}")
        return reply[0], reply[1]

    def reset(self, options: dict | None = None) -> Any:
        return self.call("reset", {"options": options})

    def kill(self) -> None:
        self.call("kill", requires_input=False)

    def close(self) -> None:
        if self.socket is not None:
            self.socket.close(linger=0)
            self.socket = None


class GR00TRemotePolicy:
    """A GR00T policy server as a `ChunkPolicy`.

    `wire`: "auto" (detect), "n1.6" or "mnp" (`groot_protocol.WIRES`); `check_widths`: probe one chunk on
    connect and refuse a server whose action groups are not as wide as the robot's.
    """

    def __init__(self, url: str, *, api_token: str | None = None, timeout_s: float = DEFAULT_TIMEOUT_S, wire: str = AUTO,
                 check_widths: bool = True) -> None:
        host, port = parse_endpoint(url)
        try:
            self.client = GR00TClient(host, port, timeout_s=timeout_s, api_token=api_token, wire=wire)
        except ValueError as exc:
            raise PolicyError(str(exc)) from None
        try:
            self.client.call("ping", requires_input=False)
        except ServerTimeout:
            self.client.close()
            raise PolicyError(
                f"no GR00T policy server answers at {url} (no reply to ping within {timeout_s:g} s); start one, "
                "e.g. Isaac-GR00T's gr00t/eval/run_gr00t_server.py or `omniclone vla-policy-server`"
            ) from None
        except PolicyError:
            self.client.close()
            raise
        try:
            modality = self.client.get_modality_config()
            for name in ("state", "action", "language"):
                if name not in modality:
                    raise PolicyError(f"{url}: modality config has no {name!r} entry")
            self.modality = modality
            video = modality["video"].modality_keys if "video" in modality else []
            if len(video) > 1:
                raise PolicyError(f"{url}: the policy expects cameras {video}; omniclone_g1 has one head camera")
            self.video_key = video[0] if video else None
            self.needs_image = self.video_key is not None
            self.state_keys = list(modality["state"].modality_keys)
            unknown = [k for k in self.state_keys if k not in GROUPS]
            if unknown:
                raise PolicyError(f"{url}: state keys {unknown} are not groups of omniclone_g1's modality.json ({', '.join(GROUPS)})")
            self.action_keys = list(modality["action"].modality_keys)
            unknown = [k for k in self.action_keys if k not in GROUPS and k not in BASE_GROUPS]
            if unknown:
                raise PolicyError(f"{url}: action keys {unknown} are neither omniclone_g1 groups nor {', '.join(BASE_GROUPS)}")
            self.language_key = modality["language"].modality_keys[0]
            self.action_names = group_names(self.action_keys)
            self._action_dims = [len(group_names([k])) for k in self.action_keys]
            self.chunk_size = len(modality["action"].delta_indices)
            self._video_offsets = list(modality["video"].delta_indices) if self.needs_image else []
            self._state_offsets = list(modality["state"].delta_indices)
            self.observation_offsets = tuple(sorted(set(self._video_offsets) | set(self._state_offsets)))
            self.description = f"GR00T policy server {url}"
            if check_widths:
                self._check_widths()
        except PolicyError:
            self.client.close()
            raise

    @property
    def wire(self) -> str:
        return self.client.wire

    def _check_widths(self) -> None:
        """One chunk for a neutral observation (standing, a black image, no task): the server's action widths."""
        standing = default_command().to_vector()
        image = np.zeros((HEAD_CAMERA_HEIGHT, HEAD_CAMERA_WIDTH, 3), np.uint8)
        offsets = self.observation_offsets
        probe = PolicyObservation(0, 0.0, [standing] * len(offsets), [image] * len(offsets) if self.needs_image else None, "")
        action, _ = self.client.get_action(self.observation_message(probe))
        self._action_groups(action)
        self.client.reset()

    def _action_groups(self, action: dict) -> list[np.ndarray]:
        """The (steps, width) array of each action group; a group of another width is one line naming it and both widths."""
        parts, wrong = [], []
        for key, dim in zip(self.action_keys, self._action_dims, strict=True):
            arr = action.get(key)
            if not isinstance(arr, np.ndarray) or arr.ndim != 3 or arr.shape[0] != 1:
                shape = getattr(arr, "shape", type(arr).__name__)
                raise PolicyError(f"{self.client.address}: action[{key!r}] is {shape}; expected (1, steps, {dim})")
            if arr.shape[2] != dim:
                wrong.append(f"{key!r} is {arr.shape[2]} wide on the server, {dim} on omniclone_g1")
            parts.append(arr[0])
        if wrong:
            raise PolicyError(f"{self.client.address}: action group widths differ: {'; '.join(wrong)}")
        return parts

    def observation_message(self, obs: PolicyObservation) -> dict:
        """The nested, batched (B = 1) GR00T observation of one of our observations."""
        index = {off: i for i, off in enumerate(self.observation_offsets)}
        states = obs.state_array()
        picked = states[[index[o] for o in self._state_offsets]]
        state = {key: np.ascontiguousarray(picked[None, :, slice(*GROUPS[key])], dtype=np.float32) for key in self.state_keys}
        message = {"state": state, "language": {self.language_key: [[obs.task]]}}
        if self.needs_image:
            video = obs.image_array()[[index[o] for o in self._video_offsets]][None]
            message["video"] = {self.video_key: np.ascontiguousarray(video)}
        return message

    def predict_chunk(self, observation: PolicyObservation) -> np.ndarray:
        action, _ = self.client.get_action(self.observation_message(observation))
        parts = self._action_groups(action)
        lengths = {p.shape[0] for p in parts}
        if len(lengths) != 1:
            raise PolicyError(f"{self.client.address}: action groups have different lengths {sorted(lengths)}")
        return np.concatenate(parts, axis=1).astype(np.float64)

    def reset(self) -> None:
        self.client.reset()

    def close(self) -> None:
        self.client.close()
