"""Both GR00T wire generations, against recorded byte fixtures and an independent peer of each (tests/vla/groot_reference.py).

The fixtures under fixtures/groot_wire/ were captured from the reference encoders (run this file as a script to
write them again); omniclone's codec must read them and, for the same message, write the same bytes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from omniclone.collect.layout import GROUPS
from omniclone.vla.groot_client import GR00TClient, GR00TRemotePolicy
from omniclone.vla.groot_protocol import LANGUAGE_KEY, WIRES, ModalitySpec, ProtocolError, omniclone_modality, pack, unpack_detect
from omniclone.vla.groot_server import ChunkPolicyService, GR00TPolicyServer
from omniclone.vla.policy import PolicyError, PolicyObservation
from tests.vla import groot_reference as ref
from tests.vla.helpers import STANDING, RampPolicy, ramp_chunk

FIXTURES = Path(__file__).parent / "fixtures" / "groot_wire"
WIDTHS = {g: end - start for g, (start, end) in GROUPS.items()}


def fixture_observation() -> dict:
    return {
        "video": {"ego_view": np.arange(1 * 1 * 4 * 6 * 3, dtype=np.uint8).reshape(1, 1, 4, 6, 3)},
        "state": {g: (np.arange(w, dtype=np.float32) / 8 + i).reshape(1, 1, w) for i, (g, w) in enumerate(WIDTHS.items())},
        "language": {LANGUAGE_KEY: [["wave"]]},
    }


def fixture_messages(modality_type) -> dict:
    """The three captured messages; `modality_type` builds a modality config (the reference's or ours)."""
    ours = omniclone_modality(16)
    modality = {k: modality_type(**{f: getattr(v, f) for f in ("delta_indices", "modality_keys", "sin_cos_embedding_keys",
                                                                 "mean_std_embedding_keys", "action_configs")})
                for k, v in ours.items()}
    action = {g: (np.arange(16 * w, dtype=np.float32).reshape(1, 16, w) / 100) for g, w in WIDTHS.items()}
    return {
        "request_get_action": {"endpoint": "get_action", "data": {"observation": fixture_observation(), "options": None}, "api_token": "s3cret"},
        "reply_modality_config": modality,
        "reply_get_action": [action, {}],
    }


def fixture_path(generation: str, name: str) -> Path:
    return FIXTURES / f"{generation.replace('.', '_')}_{name}.msgpack"


def write_fixtures() -> None:
    FIXTURES.mkdir(parents=True, exist_ok=True)
    for generation in (ref.N16, ref.CURRENT):
        for name, message in fixture_messages(ref.RefModalityConfig).items():
            fixture_path(generation, name).write_bytes(ref.dumps(message, generation))


def assert_same(a, b) -> None:
    """Equal nested messages: arrays by dtype, shape and value; modality configs by their fields."""
    if isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)
    elif isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b)
        for key in a:
            assert_same(a[key], b[key])
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b)
        for x, y in zip(a, b):
            assert_same(x, y)
    elif hasattr(a, "modality_keys"):
        assert vars(a) == vars(b)
    else:
        assert a == b


def test_the_fixtures_are_what_the_reference_encoders_write():
    assert WIRES == (ref.N16, ref.CURRENT)
    for generation in WIRES:
        for name, message in fixture_messages(ref.RefModalityConfig).items():
            assert fixture_path(generation, name).read_bytes() == ref.dumps(message, generation), f"{generation} {name}"


@pytest.mark.parametrize("generation", WIRES)
def test_our_codec_reads_each_generation_and_writes_it_byte_for_byte(generation):
    for name, expected in fixture_messages(ModalitySpec).items():
        recorded = fixture_path(generation, name).read_bytes()
        decoded, detected = unpack_detect(recorded)
        assert detected == generation, name
        assert_same(expected, decoded)
        assert pack(expected, generation) == recorded, name
    # a message that holds no array or modality config tells nothing, and is the same in both
    assert unpack_detect(pack({"endpoint": "ping"}, generation)) == ({"endpoint": "ping"}, None)


def test_the_codec_refuses_what_would_need_pickle_and_mixed_generations():
    with pytest.raises(TypeError, match="object and structured arrays are refused"):
        pack({"x": np.array([{"a": 1}], dtype=object)}, "mnp")
    forged = ref.msgpack.packb({b"nd": True, b"type": "|O", b"kind": b"O", b"shape": [1], b"data": b"\x80\x04K\x01."})
    with pytest.raises(ProtocolError, match="refusing an object or structured msgpack_numpy array"):
        unpack_detect(forged)
    arr = np.zeros(2, np.float32)
    mixed = ref.msgpack.packb([ref.encoder(ref.N16)(arr), ref.encoder(ref.CURRENT)(arr)])
    with pytest.raises(ProtocolError, match="mixing both GR00T wire generations"):
        unpack_detect(mixed)
    # a numpy scalar in msgpack_numpy's form reads as a plain number
    assert unpack_detect(ref.msgpack.packb({b"nd": False, b"type": "<f8", b"data": np.float64(2.5).tobytes()}))[0] == 2.5


def reference_modality(chunk: int = 16) -> dict:
    return {k: ref.RefModalityConfig(**vars(v)) for k, v in omniclone_modality(chunk).items()}


def observation(rng) -> PolicyObservation:
    return PolicyObservation(3, 0.06, [STANDING + rng.normal(0, 0.01, STANDING.shape)], [rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)], "wave")


@pytest.mark.parametrize("generation", WIRES)
def test_our_client_detects_the_generation_of_a_reference_server(generation, rng):
    with ref.RefServer(generation, reference_modality(), WIDTHS) as server:
        remote = GR00TRemotePolicy(server.url, timeout_s=5)
        try:
            assert remote.wire == generation and remote.client.detected_wire == generation
            obs = observation(rng)
            chunk = remote.predict_chunk(obs)
            expected = np.concatenate([np.full((16, w), 0.01 * (i + 1)) for i, w in enumerate(WIDTHS.values())], axis=1)
            np.testing.assert_allclose(chunk, expected, rtol=1e-6)
            sent = server.requests[-1]["data"]["observation"]  # as the reference server's own decoder read it
            assert isinstance(sent["video"]["ego_view"], np.ndarray) and sent["video"]["ego_view"].shape == (1, 1, 48, 64, 3)
            assert np.array_equal(sent["video"]["ego_view"][0, 0], obs.images[0])
            for g, (start, end) in GROUPS.items():
                np.testing.assert_array_equal(sent["state"][g][0, 0], obs.state_array()[0, start:end])
            assert sent["language"] == {LANGUAGE_KEY: [["wave"]]}
        finally:
            remote.close()


@pytest.mark.parametrize("generation", WIRES)
def test_a_reference_client_of_each_generation_gets_its_own_generation_from_our_server(generation, rng):
    with GR00TPolicyServer(ChunkPolicyService(RampPolicy(chunk_size=16, needs_image=True))).start() as server:
        client = ref.RefClient(generation, server.port)
        other = ref.RefClient(WIRES[1 - WIRES.index(generation)], server.port)
        try:
            assert client.call("ping", requires_input=False) == {"status": "ok", "message": "Server is running"}
            config = client.call("get_modality_config", requires_input=False)
            assert all(isinstance(c, ref.RefModalityConfig) for c in config.values())
            assert config["state"].modality_keys == list(GROUPS) and config["action"].delta_indices == list(range(16))
            obs = {"video": {"ego_view": rng.integers(0, 256, (1, 1, 48, 64, 3), dtype=np.uint8)},
                   "state": {g: STANDING[None, None, s:e].astype(np.float32) for g, (s, e) in GROUPS.items()},
                   "language": {LANGUAGE_KEY: [["wave"]]}}
            for caller in (client, other, client):  # two generations on one server, each answered in its own
                action, info = caller.call("get_action", {"observation": obs, "options": None})
                assert info == {}
                expected = ramp_chunk(0, 16)
                for g, (s, e) in GROUPS.items():
                    assert isinstance(action[g], np.ndarray) and action[g].dtype == np.float32 and action[g].shape == (1, 16, e - s)
                    np.testing.assert_allclose(action[g][0], expected[:, s:e], atol=1e-6)
            assert isinstance(other.call("get_modality_config", requires_input=False)["video"], ref.RefModalityConfig)
        finally:
            client.close()
            other.close()


def test_a_forced_wire_is_spoken_whatever_the_peer(rng):
    # our client forced to the current generation, against an N1.6 server: it sends msgpack_numpy arrays, which
    # that server cannot read, and says so as the server's error
    with ref.RefServer(ref.N16, reference_modality(), WIDTHS) as server:
        with pytest.raises(PolicyError) as err:
            GR00TRemotePolicy(server.url, timeout_s=5, wire="mnp")
        assert str(err.value) == (f"{server.url}: server error on 'get_action': Video key 'ego_view' must be a numpy array. "
                                  "Got <class 'dict'>")
        remote = GR00TRemotePolicy(server.url, timeout_s=5, wire="n1.6")
        assert remote.wire == "n1.6" and remote.predict_chunk(observation(rng)).shape == (16, 47)
        remote.close()
    # our server forced to N1.6: a current-generation client then gets configs it does not know (plain dicts)
    with GR00TPolicyServer(ChunkPolicyService(RampPolicy(chunk_size=16)), wire="n1.6").start() as server:
        client = ref.RefClient(ref.CURRENT, server.port)
        config = client.call("get_modality_config", requires_input=False)
        assert set(config["state"]) == {"__ModalityConfig_class__", "as_json"}
        client.close()
    with pytest.raises(PolicyError, match="GR00T wire 'n1.5': expected one of auto, n1.6, mnp"):
        GR00TRemotePolicy("zmq://127.0.0.1:1", wire="n1.5")


@pytest.mark.parametrize("generation", WIRES)
def test_a_wrong_or_missing_token_says_so(generation):
    with ref.RefServer(generation, reference_modality(), WIDTHS, api_token="s3cret") as server:
        for token in ("wrong", None):
            with pytest.raises(PolicyError) as err:
                GR00TRemotePolicy(server.url, api_token=token, timeout_s=5)
            assert str(err.value) == f"{server.url}: wrong or missing API token (the server refused 'ping': Unauthorized: Invalid API token)"
        remote = GR00TRemotePolicy(server.url, api_token="s3cret", timeout_s=5)
        remote.close()
    with GR00TPolicyServer(ChunkPolicyService(RampPolicy(chunk_size=16)), api_token="s3cret").start() as ours:
        client = GR00TClient("127.0.0.1", ours.port, timeout_s=5, api_token="nope")
        with pytest.raises(PolicyError) as err:
            client.get_modality_config()
        assert str(err.value) == f"{ours.url}: wrong or missing API token (the server refused 'get_modality_config': Unauthorized: Invalid API token)"
        client.close()


def test_a_server_that_answers_with_an_error_is_reported_as_such():
    with ref.RefServer(ref.CURRENT, reference_modality(), WIDTHS, fail={"get_modality_config": "CUDA out of memory"}) as server:
        with pytest.raises(PolicyError) as err:
            GR00TRemotePolicy(server.url, timeout_s=5)
        assert str(err.value) == f"{server.url}: server error on 'get_modality_config': CUDA out of memory"
    with ref.RefServer(ref.N16, {}, WIDTHS) as server:  # a policy without modality configs: Isaac-GR00T answers {}
        with pytest.raises(PolicyError) as err:
            GR00TRemotePolicy(server.url, timeout_s=5)
        assert str(err.value) == f"{server.url}: get_modality_config returned no modality configs"


def test_only_a_silent_server_is_a_timeout():
    import zmq

    mute = zmq.Context.instance().socket(zmq.REP)
    port = mute.bind_to_random_port("tcp://127.0.0.1")
    try:
        with pytest.raises(PolicyError) as err:
            GR00TRemotePolicy(f"zmq://127.0.0.1:{port}", timeout_s=0.2)
        assert str(err.value) == (f"no GR00T policy server answers at zmq://127.0.0.1:{port} (no reply to ping within 0.2 s); start one, "
                                  "e.g. Isaac-GR00T's gr00t/eval/run_gr00t_server.py or `omniclone vla-policy-server`")
    finally:
        mute.close(linger=0)


@pytest.mark.parametrize("generation", WIRES)
def test_action_groups_of_other_widths_are_one_line_naming_the_group_and_both_widths(generation, rng):
    hands7 = {**WIDTHS, "left_hand": 7}
    with ref.RefServer(generation, reference_modality(30), hands7) as server:
        with pytest.raises(PolicyError) as err:
            GR00TRemotePolicy(server.url, timeout_s=5)
        assert str(err.value) == f"{server.url}: action group widths differ: 'left_hand' is 7 wide on the server, 6 on omniclone_g1"
        assert [r["endpoint"] for r in server.requests] == ["ping", "get_modality_config", "get_action"]
        probe = server.requests[-1]["data"]["observation"]  # the neutral probe: standing still, a black head-camera image
        assert probe["video"]["ego_view"].shape == (1, 1, 480, 640, 3) and not probe["video"]["ego_view"].any()
        np.testing.assert_allclose(np.concatenate([probe["state"][g][0, 0] for g in GROUPS]), STANDING, atol=1e-7)
    both = {**WIDTHS, "left_hand": 7, "head": 3}
    with ref.RefServer(generation, reference_modality(30), both) as server:
        with pytest.raises(PolicyError) as err:
            GR00TRemotePolicy(server.url, timeout_s=5)
        assert str(err.value) == (f"{server.url}: action group widths differ: 'left_hand' is 7 wide on the server, 6 on omniclone_g1; "
                                  "'head' is 3 wide on the server, 2 on omniclone_g1")


if __name__ == "__main__":
    write_fixtures()
    print(f"wrote {sorted(p.name for p in FIXTURES.iterdir())}")
