"""The wire format: exact round trips, exact sizes, and a refusal with the right reason for every kind of bad packet."""

import struct

import numpy as np
import pytest

from omniclone.embodiment import joint_limits
from omniclone.teleop import wire
from omniclone.runtime.clock import clock_domain_id
from omniclone.teleop.wire import FLAG_BODIES, FLAG_HAND, FLAG_HEAD, FLAG_MAC, FLAG_VELOCITIES, PacketMeta, WireError, decode, encode, packet_size
from tests.helpers import swaying_clip

KEY = bytes(range(32))
META = PacketMeta(session=7, clock_id=clock_domain_id(), sequence=1_700_000_000_000_000, t_capture_ns=10_000, t_retargeted_ns=12_500, t_sent_ns=13_000)


@pytest.fixture(scope="module")
def frame():
    f = swaying_clip().frame(17)
    f.head_pos = np.array([0.2, -0.4])
    f.hand_pos = np.linspace(0.0, 1.0, 12)
    return f


def reason(data, **kw) -> str:
    with pytest.raises(WireError) as exc:
        decode(data, **kw)
    return exc.value.reason


def test_round_trip_of_every_field_at_float32_precision(frame):
    data = encode(frame, META, key=KEY)
    assert len(data) == packet_size(FLAG_VELOCITIES | FLAG_BODIES | FLAG_HEAD | FLAG_HAND | FLAG_MAC, 12) == 1244
    p = decode(data, key=KEY, require_auth=True)
    assert p.meta == META and p.authenticated and p.has_velocities and p.size == 1244
    g = p.frame
    assert g.time == frame.time
    for name in ("root_pos", "root_quat", "joint_pos", "joint_vel", "root_lin_vel", "root_ang_vel", "body_pos", "body_quat", "head_pos", "hand_pos"):
        a, b = getattr(g, name), getattr(frame, name)
        assert a.shape == b.shape, name
        np.testing.assert_allclose(a, b, atol=2e-6 * max(1.0, float(np.abs(b).max())), err_msg=name)


def test_minimal_packet_is_192_bytes_and_marks_missing_velocities(frame):
    data = encode(frame, META, velocities=False, bodies=False)
    assert len(data) == 48 + 4 * (3 + 4 + 29 + 2 + 12) and packet_size(0) == 192
    p = decode(data)
    assert not p.has_velocities and not p.authenticated
    assert p.frame.body_pos is None and np.all(p.frame.joint_vel == 0)


def test_size_magic_version_kind_flags_are_checked(frame):
    data = encode(frame, META)
    assert reason(data[:47]) == "size"
    assert reason(data[:-1]) == "size"
    assert reason(data + b"\0") == "size"
    assert reason(b"XC" + data[2:]) == "magic"
    assert reason(data[:2] + bytes([2]) + data[3:]) == "version"
    assert reason(data[:3] + bytes([9]) + data[4:]) == "kind"
    flags = struct.unpack_from("<H", data, 4)[0]
    assert reason(data[:4] + struct.pack("<H", flags | 1 << 12) + data[6:]) == "flags"
    assert reason(data[:4] + struct.pack("<H", flags & ~FLAG_HAND) + data[6:]) == "flags"  # hand_dof without the flag


def test_nonfinite_and_out_of_range_values_are_refused(frame):
    offset = wire.HEADER.size + 4 * 7  # joint_pos[0]
    data = bytearray(encode(frame, META))
    struct.pack_into("<f", data, offset, float("nan"))
    assert reason(bytes(data)) == "nonfinite"
    lim = joint_limits()
    struct.pack_into("<f", data, offset, float(lim.upper[0] + 0.5))
    with pytest.raises(WireError, match=r"joint_pos\[0\]") as exc:
        decode(bytes(data))
    assert exc.value.reason == "range"
    struct.pack_into("<f", data, offset, float(lim.upper[0] + 0.05))  # inside the tolerance: clamped to the limit
    assert decode(bytes(data)).frame.joint_pos[0] == pytest.approx(lim.upper[0])
    quat = bytearray(encode(frame, META))
    struct.pack_into("<4f", quat, wire.HEADER.size + 12, 2.0, 0.0, 0.0, 0.0)
    with pytest.raises(WireError, match="root_quat"):
        decode(bytes(quat))
    far = bytearray(encode(frame, META))
    struct.pack_into("<f", far, wire.HEADER.size, 5000.0)
    assert reason(bytes(far)) == "range"


def test_authentication(frame):
    signed = encode(frame, META, key=KEY)
    assert reason(signed, key=bytes(32), require_auth=True) == "bad_tag"
    tampered = bytearray(signed)
    tampered[60] ^= 1
    assert reason(bytes(tampered), key=KEY, require_auth=True) == "bad_tag"
    assert reason(encode(frame, META), key=KEY, require_auth=True) == "unauthenticated"
    assert decode(signed).authenticated is False  # a receiver without a key (loopback) takes signed packets unchecked
