"""docs/wire_protocol.md against the implementation: its header and payload tables, its size table, and its
plain-Python example sender (byte-identical to `wire.encode`, accepted by a real `Receiver` over loopback)."""

import re
import struct
import time
from pathlib import Path

import numpy as np
import pytest

from omniclone.embodiment.g1 import DEFAULT_JOINT_POS
from omniclone.motion.frame import ReferenceFrame
from omniclone.teleop import wire
from omniclone.runtime.frame_buffer import FrameBuffer
from omniclone.runtime.clock import clock_domain_id
from omniclone.teleop.receiver import Receiver, ReceiverConfig

DOC = Path(__file__).resolve().parents[2] / "docs" / "wire_protocol.md"


@pytest.fixture(scope="module")
def doc() -> str:
    return DOC.read_text()


def _table(doc: str, heading: str) -> list[list[str]]:
    """Rows (cells stripped, separator and header rows removed) of the first table after `heading`."""
    section = doc.split(heading, 1)[1]
    rows = []
    for line in section.splitlines():
        if line.startswith("|"):
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
        elif rows:
            break
    return [r for r in rows[1:] if not set("".join(r)) <= set("-: ")]


@pytest.fixture(scope="module")
def example(doc: str) -> dict:
    block = doc.split("<!-- wire-example:begin -->", 1)[1].split("<!-- wire-example:end -->", 1)[0]
    code = block.split("```python", 1)[1].rsplit("```", 1)[0]
    namespace: dict = {"__name__": "wire_example"}
    exec(compile(code, str(DOC), "exec"), namespace)  # noqa: S102 - our own documentation
    return namespace


def test_header_table_is_the_implementation_header(doc):
    rows = _table(doc, "### Header")
    assert [r[3] for r in rows][:3] == ["magic", "version", "kind"]
    assert "<" + "".join(r[2] for r in rows) == wire.HEADER.format
    offset = 0
    for r in rows:
        assert int(r[0]) == offset, f"{r[3]} documented at offset {r[0]}, packed at {offset}"
        assert int(r[1]) == struct.calcsize("<" + r[2])
        offset += int(r[1])
    assert offset == wire.HEADER.size == 48


def test_payload_table_matches_payload_floats(doc):
    rows = {r[0]: int(r[2]) for r in _table(doc, "### Payload") if r[2].isdigit()}
    assert rows["always"] == wire.payload_floats(0, 0)
    for flag in (wire.FLAG_VELOCITIES, wire.FLAG_BODIES, wire.FLAG_HEAD):
        assert rows[str(flag)] == wire.payload_floats(flag, 0) - wire.payload_floats(0, 0)
    assert wire.payload_floats(wire.FLAG_HAND, 7) - wire.payload_floats(0, 0) == 7  # "hand_dof" floats


def test_size_table_matches_packet_size(doc):
    rows = _table(doc, "### Sizes")
    assert rows
    for label, flags, size in rows:
        hand = 32 if "32 hand" in label else 12 if int(flags) & wire.FLAG_HAND else 0
        assert int(size.split()[0]) == wire.packet_size(int(flags), hand), (flags, size)
    assert wire.MAX_PACKET_BYTES == 1324


def _frame(example, t: float) -> tuple[ReferenceFrame, np.ndarray]:
    yaw = 0.25
    quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    joints = np.array(example["STAND"], dtype=np.float64)
    joints[15] = -0.4
    frame = ReferenceFrame(t, np.array([0.1, -0.2, 0.76]), quat, joints, np.zeros(29), np.zeros(3), np.zeros(3))
    return frame, joints


@pytest.mark.parametrize("key", [None, bytes(range(32))])
def test_example_encoder_is_byte_identical_to_wire_encode(example, key):
    frame, joints = _frame(example, 3.25)
    session, clock, sequence, t_capture, t_sent = 0xDEADBEEF, example["clock_id"](), 1_700_000_000_000_000, 123_456_789, 123_999_000
    ours = example["encode_frame"](session, clock, sequence, t_capture, t_sent, frame.time, frame.root_pos, frame.root_quat, joints, key)
    meta = wire.PacketMeta(session, clock, sequence, t_capture, t_capture, t_sent)
    assert ours == wire.encode(frame, meta, key=key, velocities=False, bodies=False)
    packet = wire.decode(ours, key=key, require_auth=key is not None)
    assert packet.authenticated == (key is not None) and not packet.has_velocities
    assert packet.size == (208 if key else 192)
    assert (packet.meta.session, packet.meta.clock_id, packet.meta.sequence) == (session, clock, sequence)
    assert (packet.meta.t_capture_ns, packet.meta.t_sent_ns) == (t_capture, t_sent)
    np.testing.assert_allclose(packet.frame.root_quat, frame.root_quat, atol=1e-7)  # w x y z on the wire
    np.testing.assert_allclose(packet.frame.joint_pos, joints, atol=1e-6)
    assert packet.frame.time == 3.25
    if key is not None:
        with pytest.raises(wire.WireError) as err:
            wire.decode(ours[:-1] + bytes([ours[-1] ^ 1]), key=key, require_auth=True)
        assert err.value.reason == "bad_tag"


def test_example_clock_id_and_stand_pose_are_omniclones(example):
    assert example["clock_id"]() == clock_domain_id()
    np.testing.assert_allclose(example["STAND"], DEFAULT_JOINT_POS, atol=5e-4)


def test_example_sender_streams_to_a_real_receiver(example):
    buffer = FrameBuffer(depth=2)
    receiver = Receiver(ReceiverConfig(listen=("127.0.0.1", 0), fill_bodies=True), buffer)
    host, port = receiver.open()
    receiver.start()
    try:
        example["main"](host, port, seconds=0.4, rate_hz=50.0)
        deadline = time.monotonic() + 2.0
        while receiver.counters.datagrams < 20 and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        receiver.stop()
    c = receiver.counters
    assert (c.datagrams, c.accepted, c.rejected, c.sessions) == (20, 20, 0, 1), receiver.last_error
    assert receiver.clock.same_domain  # the example's clock id is the receiver's: exact latencies
    tick = buffer.tick(time.monotonic_ns() + 10**9)
    frame = tick.current.frame
    assert tick.skipped == 19 and len(buffer) == 0
    assert frame.time == pytest.approx(19 / 50)
    assert frame.body_pos.shape == (30, 3) and frame.body_pos[0, 2] == pytest.approx(0.76, abs=1e-6)  # pelvis by FK
    expected_shoulder = 0.2 - 0.8 * (1 - np.cos(2 * np.pi * 0.5 * 19 / 50)) / 2
    assert frame.joint_pos[15] == pytest.approx(expected_shoulder, abs=1e-6)
    assert frame.joint_vel[15] == pytest.approx(-0.8 * np.pi * 0.5 * np.sin(2 * np.pi * 0.5 * 18.5 / 50), rel=0.02)  # differenced


def test_wire_example_markers_exist(doc):
    assert len(re.findall(r"<!-- wire-example:(begin|end) -->", doc)) == 2
