"""The GR00T policy-server protocol: our client against our loopback server, and both against the raw wire format."""

from __future__ import annotations

import io
import time

import msgpack
import numpy as np
import pytest
import zmq

from omniclone.collect.layout import ACTION_NAMES, GROUPS, STATE_DIM
from omniclone.vla.action_space import BASE_KEYS
from omniclone.vla.groot_client import GR00TClient, GR00TRemotePolicy, parse_endpoint
from omniclone.vla.groot_protocol import LANGUAGE_KEY, ModalitySpec, omniclone_modality
from omniclone.vla.groot_server import ChunkPolicyService, GR00TPolicyServer
from omniclone.vla.policy import PolicyError, PolicyObservation

H, W = 48, 64


class EchoPolicy:
    """A chunk computed from everything the observation holds, so any corruption on the way shows."""

    description = "echo policy"
    action_names = ACTION_NAMES
    chunk_size = 16
    observation_offsets = (-1, 0)
    needs_image = True

    def __init__(self) -> None:
        self.resets = 0
        self.seen: list[PolicyObservation] = []

    def predict_chunk(self, obs: PolicyObservation) -> np.ndarray:
        self.seen.append(obs)
        state = obs.state_array()
        base = state[-1] + 0.001 * (state[-1] - state[0]) + 0.0001 * len(obs.task)
        image_term = obs.image_array().mean(axis=(0, 1, 2, 3)) / 255.0
        return np.stack([base + 0.01 * i + 0.001 * image_term for i in range(self.chunk_size)])

    def reset(self) -> None:
        self.resets += 1

    def close(self) -> None:
        pass


def observation(rng, task="pick up the red cube") -> PolicyObservation:
    states = [rng.normal(size=STATE_DIM) for _ in range(2)]
    images = [rng.integers(0, 256, (H, W, 3), dtype=np.uint8) for _ in range(2)]
    return PolicyObservation(tick=7, time=0.14, states=states, images=images, task=task)


@pytest.fixture
def served():
    policy = EchoPolicy()
    server = GR00TPolicyServer(ChunkPolicyService(policy), api_token="s3cret").start()
    yield policy, server
    server.close()


def test_remote_policy_round_trips_through_the_loopback_server(served, rng):
    policy, server = served
    assert server.host == "127.0.0.1"  # loopback unless told otherwise
    remote = GR00TRemotePolicy(server.url, api_token="s3cret", timeout_s=5)
    try:
        assert remote.chunk_size == 16 and remote.observation_offsets == (-1, 0)
        assert remote.action_names == ACTION_NAMES and remote.video_key == "ego_view" and remote.language_key == LANGUAGE_KEY
        obs = observation(rng)
        chunk = remote.predict_chunk(obs)
        seen = policy.seen[-1]
        direct = EchoPolicy().predict_chunk(obs)
        # float32 on the wire (the protocol's state and action dtype), exact images and text
        np.testing.assert_allclose(chunk, direct, rtol=0, atol=2e-6)
        np.testing.assert_allclose(seen.state_array(), obs.state_array(), rtol=0, atol=0)
        assert np.array_equal(seen.image_array(), obs.image_array()) and seen.task == obs.task
        assert policy.resets == 1  # after the width probe on connect
        remote.reset()
        assert policy.resets == 2
    finally:
        remote.close()


def test_tokens_garbage_and_bad_observations_get_errors_and_the_server_lives_on(served, rng):
    policy, server = served
    host, port = parse_endpoint(server.url)
    intruder = GR00TClient(host, port, timeout_s=5, api_token="wrong")
    with pytest.raises(PolicyError, match="Unauthorized"):
        intruder.get_modality_config()
    intruder.close()
    client = GR00TClient(host, port, timeout_s=5, api_token="s3cret")
    with pytest.raises(PolicyError, match="Unknown endpoint"):
        client.call("teleport", {})
    remote = GR00TRemotePolicy(server.url, api_token="s3cret", timeout_s=5)
    message = remote.observation_message(observation(rng))
    message["state"]["left_arm"] = message["state"]["left_arm"].astype(np.float64)
    with pytest.raises(PolicyError, match="left_arm.*float32"):
        client.get_action(message)
    raw = zmq.Context.instance().socket(zmq.REQ)
    raw.setsockopt(zmq.RCVTIMEO, 5000)
    raw.connect(f"tcp://{host}:{port}")
    raw.send(b"\xc1 not msgpack")
    assert "error" in msgpack.unpackb(raw.recv())
    raw.close(linger=0)
    assert client.ping() and remote.predict_chunk(observation(rng)).shape == (16, 47)
    assert server.rejected == 1 and server.errors >= 3
    remote.close()
    client.close()


def _isaac_encode(obj):
    """The encoder of Isaac-GR00T's MsgSerializer, rewritten from its documented format for this test."""
    if isinstance(obj, np.ndarray):
        buf = io.BytesIO()
        np.save(buf, obj, allow_pickle=False)
        return {"__ndarray_class__": True, "as_npy": buf.getvalue()}
    return obj


def _isaac_decode(obj):
    if "__ndarray_class__" in obj:
        return np.load(io.BytesIO(obj["as_npy"]), allow_pickle=False)
    return obj


def test_server_speaks_the_wire_format_an_isaac_gr00t_client_sends(served, rng):
    _, server = served
    sock = zmq.Context.instance().socket(zmq.REQ)
    sock.setsockopt(zmq.RCVTIMEO, 5000)
    sock.connect(f"tcp://127.0.0.1:{server.port}")

    def call(request):
        sock.send(msgpack.packb(request, default=_isaac_encode))
        return msgpack.unpackb(sock.recv(), object_hook=_isaac_decode)

    assert call({"endpoint": "ping", "api_token": "s3cret"}) == {"status": "ok", "message": "Server is running"}
    config = call({"endpoint": "get_modality_config", "api_token": "s3cret"})
    assert set(config) == {"video", "state", "action", "language"}
    state_cfg = config["state"]
    assert state_cfg["__ModalityConfig_class__"] is True
    assert set(state_cfg["as_json"]) == {"delta_indices", "modality_keys", "sin_cos_embedding_keys", "mean_std_embedding_keys", "action_configs"}
    assert state_cfg["as_json"]["modality_keys"] == list(GROUPS) and state_cfg["as_json"]["delta_indices"] == [-1, 0]
    assert config["action"]["as_json"]["action_configs"][0] == {"rep": "ABSOLUTE", "type": "NON_EEF", "format": "DEFAULT", "state_key": None}
    obs = {
        "video": {"ego_view": rng.integers(0, 256, (1, 2, H, W, 3), dtype=np.uint8)},
        "state": {g: rng.normal(size=(1, 2, end - start)).astype(np.float32) for g, (start, end) in GROUPS.items()},
        "language": {LANGUAGE_KEY: [["wave"]]},
    }
    reply = call({"endpoint": "get_action", "data": {"observation": obs, "options": None}, "api_token": "s3cret"})
    assert isinstance(reply, list) and len(reply) == 2 and reply[1] == {}
    action = reply[0]
    assert set(action) == set(GROUPS)
    for g, (start, end) in GROUPS.items():
        assert action[g].dtype == np.float32 and action[g].shape == (1, 16, end - start)
    sock.close(linger=0)


class G1BaseCommandPolicy:
    """A GR00T-style G1 policy: arms, hands, waist joints and the base commands, no legs (Isaac-GR00T's G1 layout)."""

    def __init__(self) -> None:
        keys = ["left_arm", "right_arm", "left_hand", "right_hand", "waist", "base_height_command", "navigate_command"]
        self.dims = {"left_arm": 7, "right_arm": 7, "left_hand": 6, "right_hand": 6, "waist": 3, "base_height_command": 1, "navigate_command": 3}
        self.modality = {
            "video": ModalitySpec([0], ["ego_view"]),
            "state": ModalitySpec([0], ["left_leg", "right_leg", "waist", "left_arm", "right_arm", "left_hand", "right_hand"]),
            "action": ModalitySpec(list(range(30)), keys),
            "language": ModalitySpec([0], [LANGUAGE_KEY]),
        }

    def get_modality_config(self):
        return self.modality

    def reset(self, options=None):
        return {}

    def get_action(self, observation, options=None):
        assert set(observation["state"]) == set(self.modality["state"].modality_keys)
        return {k: np.full((1, 30, d), 0.1 * (i + 1), np.float32) for i, (k, d) in enumerate(self.dims.items())}, {}


def test_base_commands_and_partial_bodies_of_a_gr00t_g1_server(rng):
    with GR00TPolicyServer(G1BaseCommandPolicy()).start() as server:
        remote = GR00TRemotePolicy(server.url, timeout_s=5)
        assert remote.chunk_size == 30
        assert remote.action_names[-4:] == BASE_KEYS and len(remote.action_names) == 7 + 7 + 6 + 6 + 3 + 1 + 3
        obs = observation(rng)
        obs.states, obs.images = obs.states[-1:], obs.images[-1:]
        chunk = remote.predict_chunk(obs)
        assert chunk.shape == (30, 33)
        np.testing.assert_allclose(chunk[0, :7], 0.1)
        np.testing.assert_allclose(chunk[0, -3:], 0.7, rtol=1e-6)
        remote.close()


def test_a_silent_server_times_out_and_the_client_recovers(rng):
    ctx = zmq.Context.instance()
    mute = ctx.socket(zmq.REP)
    port = mute.bind_to_random_port("tcp://127.0.0.1")
    client = GR00TClient("127.0.0.1", port, timeout_s=0.2)
    with pytest.raises(PolicyError, match="no reply"):
        client.ping() or client.call("ping", requires_input=False)
    mute.close(linger=0)  # zmq unbinds in its I/O thread: the port frees a moment later
    deadline = time.monotonic() + 5.0
    while True:
        try:
            server = GR00TPolicyServer(ChunkPolicyService(EchoPolicy()), port=port)
            break
        except zmq.ZMQError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)
    with server.start():
        assert client.ping()  # a fresh REQ socket after the timeout
    client.close()
    with pytest.raises(PolicyError, match="no GR00T policy server answers"):
        GR00TRemotePolicy(f"zmq://127.0.0.1:{port}", timeout_s=0.2)


def test_endpoint_parsing():
    assert parse_endpoint("zmq://gpu-box:5555") == ("gpu-box", 5555)
    assert parse_endpoint("zmq://127.0.0.1") == ("127.0.0.1", 5555)
    for bad in ("127.0.0.1:5555", "http://x:1", "zmq://host:99999"):
        with pytest.raises(PolicyError):
            parse_endpoint(bad)


def test_modality_of_an_omniclone_policy_matches_the_dataset_modality_json():
    from omniclone.collect.layout import modality

    mod = omniclone_modality(16)
    recorded = modality()
    assert mod["state"].modality_keys == list(recorded["state"]) == mod["action"].modality_keys
    assert mod["video"].modality_keys == list(recorded["video"])
    assert mod["language"].modality_keys == [f"annotation.{k}" for k in recorded["annotation"]]


def test_a_state_only_policy_is_served_without_video(rng):
    """A policy that takes no image reports no "video" modality; the client then sends none and the server needs none."""
    from tests.vla.helpers import RampPolicy, ramp_chunk

    with GR00TPolicyServer(ChunkPolicyService(RampPolicy(chunk_size=16))).start() as server:
        remote = GR00TRemotePolicy(server.url, timeout_s=5)
        try:
            assert "video" not in remote.modality and not remote.needs_image and remote.video_key is None
            obs = PolicyObservation(tick=0, time=0.0, states=[rng.normal(size=STATE_DIM)], images=None, task="wave")
            message = remote.observation_message(obs)
            assert set(message) == {"state", "language"}
            # the server's policy sees tick 0 (the wire carries no tick): the ramp from its start, in float32
            np.testing.assert_allclose(remote.predict_chunk(obs), ramp_chunk(0, 16), rtol=0, atol=1e-6)
        finally:
            remote.close()
        # an image policy's server still insists on the video it declared
        with GR00TPolicyServer(ChunkPolicyService(EchoPolicy())).start() as image_server:
            client = GR00TClient("127.0.0.1", image_server.port, timeout_s=5)
            with pytest.raises(PolicyError, match="video"):
                client.get_action(message)
            client.close()
