"""The message layer against Unitree's own SDK (unitree_sdk2py): byte layout, CDR bytes and CRC32 agree exactly."""

import numpy as np
import pytest
import unitree_sdk2py.idl.default as sdk_default
from unitree_sdk2py.idl.unitree_hg.msg.dds_ import LowCmd_ as SdkLowCmd
from unitree_sdk2py.idl.unitree_hg.msg.dds_ import LowState_ as SdkLowState
from unitree_sdk2py.utils.crc import CRC

from omniclone.unitree import idl
from omniclone.unitree.lowlevel import LOWCMD, LOWSTATE, damping_command, is_damping, joint_command, robot_state, tilt_of
from omniclone.unitree.wire import WireError, crc32_core


def _random_sdk_lowcmd(rng) -> SdkLowCmd:
    m = sdk_default.unitree_hg_msg_dds__LowCmd_()
    m.mode_pr, m.mode_machine = int(rng.integers(0, 2)), int(rng.integers(0, 256))
    for mc in m.motor_cmd:
        mc.mode = int(rng.integers(0, 2))
        mc.q, mc.dq, mc.tau, mc.kp, mc.kd = (float(v) for v in rng.normal(size=5) * [1, 5, 10, 50, 2])
        mc.reserve = int(rng.integers(0, 2**32))
    m.reserve = [int(v) for v in rng.integers(0, 2**32, size=4)]
    return m


def _random_sdk_lowstate(rng) -> SdkLowState:
    s = sdk_default.unitree_hg_msg_dds__LowState_()
    s.version = [int(v) for v in rng.integers(0, 2**32, size=2)]
    s.mode_pr, s.mode_machine, s.tick = 0, 5, int(rng.integers(0, 2**32))
    imu = s.imu_state
    imu.quaternion, imu.gyroscope = [float(v) for v in rng.normal(size=4)], [float(v) for v in rng.normal(size=3)]
    imu.accelerometer, imu.rpy, imu.temperature = [float(v) for v in rng.normal(size=3)], [float(v) for v in rng.normal(size=3)], -7
    for ms in s.motor_state:
        ms.mode = int(rng.integers(0, 256))
        ms.q, ms.dq, ms.ddq, ms.tau_est, ms.vol = (float(v) for v in rng.normal(size=5))
        ms.temperature = [int(v) for v in rng.integers(-300, 300, size=2)]
        ms.sensor = [int(v) for v in rng.integers(0, 2**32, size=2)]
        ms.motorstate = int(rng.integers(0, 2**32))
        ms.reserve = [int(v) for v in rng.integers(0, 2**32, size=4)]
    s.wireless_remote = [int(v) for v in rng.integers(0, 256, size=40)]
    s.reserve = [int(v) for v in rng.integers(0, 2**32, size=4)]
    return s


def test_layouts_have_the_sdk_sizes():
    # C layout: the SDK's struct.pack formats (1004 and 2092 bytes); CDR: its serialiser's output.
    assert LOWCMD.dtype.itemsize == 1004 and LOWSTATE.dtype.itemsize == 2092
    assert LOWCMD.wire_size == len(sdk_default.unitree_hg_msg_dds__LowCmd_().serialize()) == 1004
    assert LOWSTATE.wire_size == len(sdk_default.unitree_hg_msg_dds__LowState_().serialize()) == 2092


@pytest.mark.parametrize("make, layout, sdk_type", [(_random_sdk_lowcmd, LOWCMD, SdkLowCmd), (_random_sdk_lowstate, LOWSTATE, SdkLowState)])
def test_crc_and_bytes_match_the_sdk(rng, make, layout, sdk_type):
    crc = CRC()
    for _ in range(20):
        msg = make(rng)
        msg.crc = crc.Crc(msg)  # the SDK's compiled crc32_core over its own packing
        wire = msg.serialize()
        record = layout.decode(wire)
        assert layout.crc(record) == msg.crc
        assert layout.crc_ok(record)
        assert layout.encode(record) == wire
        back = sdk_type.deserialize(layout.encode(record))
        assert back == sdk_type.deserialize(wire)  # the SDK reads what we send as what it sent
        record["crc"] ^= 1
        assert not layout.crc_ok(record)


def test_our_idl_types_serialise_like_the_sdk_types(rng):
    # Same type names, members and order: the robot and the SDK match our topics.
    msg = _random_sdk_lowstate(rng)
    ours = idl.LowState_.deserialize(msg.serialize())
    assert ours.serialize() == msg.serialize()
    assert idl.LowCmd_.__idl_typename__ == SdkLowCmd.__idl_typename__
    assert idl.LowState_.__idl_typename__ == SdkLowState.__idl_typename__


def test_crc32_core_is_the_sdk_algorithm(rng):
    crc = CRC()
    for n in (1, 2, 7, 250, 523):
        words = rng.integers(0, 2**32, size=n, dtype=np.uint64).astype(np.uint32)
        expected = crc._crc_ctypes(words.tolist())
        assert crc32_core(words.astype("<u4").tobytes()) == expected
        if n <= 7:
            assert crc._crc_py(words.tolist()) == expected
    with pytest.raises(ValueError, match="multiple of 4"):
        crc32_core(b"abc")


def test_decode_rejects_malformed_bytes():
    wire = LOWCMD.encode(LOWCMD.new())
    with pytest.raises(WireError, match="LowCmd_: expected 1004 bytes, got 1000"):
        LOWCMD.decode(wire[:-4])
    with pytest.raises(WireError, match="header"):
        LOWCMD.decode(b"\x00\x07\x00\x00" + wire[4:])


def test_commands_and_states():
    q = np.linspace(-1, 1, 29)
    cmd = joint_command(q, np.full(29, 40.0), np.full(29, 2.0), mode_machine=6)
    assert LOWCMD.crc_ok(cmd) and int(cmd["mode_machine"]) == 6
    np.testing.assert_array_equal(cmd["motor_cmd"]["mode"], [1] * 29 + [0] * 6)
    np.testing.assert_allclose(cmd["motor_cmd"]["q"][:29], q, atol=1e-7)
    assert not is_damping(cmd)
    damp = damping_command(6, kd=3.0)
    assert is_damping(damp) and np.all(damp["motor_cmd"]["kd"][:29] == 3.0) and LOWCMD.crc_ok(damp)

    st = LOWSTATE.new()
    st["motor_state"]["q"][:29] = q
    st["imu_state"]["quaternion"] = [np.cos(0.25), np.sin(0.25), 0.0, 0.0]  # 0.5 rad roll
    st["imu_state"]["gyroscope"] = [0.0, 0.0, 1.0]
    s = robot_state(st, 1.5)
    assert s.time == 1.5
    np.testing.assert_allclose(s.joint_pos, q, atol=1e-7)
    assert tilt_of(s.imu_quat) == pytest.approx(0.5, abs=1e-6)
    # body z-rate rotated by the 0.5 rad roll into the world
    np.testing.assert_allclose(s.root_ang_vel, [0.0, -np.sin(0.5), np.cos(0.5)], atol=1e-6)
