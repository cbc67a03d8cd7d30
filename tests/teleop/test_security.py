"""Over real loopback sockets: a wrong key, an unsigned packet, a replayed packet, a replayed old session and a
stranger's address are each refused and counted; authentication is on by default off loopback."""

import socket
import time

import pytest

from omniclone.runtime.frame_buffer import FrameBuffer
from omniclone.teleop.receiver import Receiver, ReceiverConfig
from omniclone.teleop.sender import Sender
from tests.helpers import swaying_clip

KEY = bytes(range(32))


@pytest.fixture(scope="module")
def frames():
    clip = swaying_clip(seconds=0.5)
    return [clip.frame(i) for i in range(clip.num_frames)]


def _wait_for(receiver, datagrams, timeout=3.0):
    end = time.monotonic() + timeout
    while receiver.counters.datagrams < datagrams and time.monotonic() < end:
        time.sleep(0.005)
    assert receiver.counters.datagrams == datagrams


def test_wrong_key_unsigned_replay_and_stranger_are_rejected_and_counted(frames):
    buffer = FrameBuffer(depth=1)
    rx = Receiver(ReceiverConfig(listen=("127.0.0.1", 0), key=KEY, allowed_hosts=("127.0.0.1",)), buffer)
    rx.start()
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        addr = rx.address
        good = Sender(addr, key=KEY)
        captured = [good.send(frames[i], time.monotonic_ns()) for i in range(3)]
        _wait_for(rx, 3)
        assert rx.counters.accepted == 3 and rx.require_auth
        for i in range(2):
            Sender(addr, key=bytes(32)).send(frames[i], time.monotonic_ns())  # wrong key
            Sender(addr).send(frames[i], time.monotonic_ns())  # no key at all
        _wait_for(rx, 7)
        raw.sendto(captured[1], addr)  # replays of accepted packets
        raw.sendto(captured[2], addr)
        _wait_for(rx, 9)
        time.sleep(0.25)  # the first sender is silent for longer than the takeover time
        restarted = Sender(addr, key=KEY)  # a new session takes over
        restarted.send(frames[5], time.monotonic_ns())
        _wait_for(rx, 10)
        raw.sendto(captured[0], addr)  # the old session replayed after the new one started
        _wait_for(rx, 11)
        stranger = Sender(addr, key=KEY, bind="127.0.0.2")  # right key, unexpected address
        stranger.send(frames[6], time.monotonic_ns())
        stranger.send(frames[7], time.monotonic_ns())
        _wait_for(rx, 13)
        c = rx.counters.as_dict()
        assert c["accepted"] == 4 and c["sessions"] == 2
        assert c["wire_bad_tag"] == 2 and c["wire_unauthenticated"] == 2
        assert c["duplicate"] == 2 and c["old_session"] == 1 and c["address"] == 2
        assert c["rejected"] == 9 and c["accepted"] + c["rejected"] == c["datagrams"]
        assert buffer.counters.pushed == 4 and rx.sequences.newest == restarted.sequence - 1
        assert "127.0.0.2" in rx.last_error
    finally:
        raw.close()
        rx.stop()


def test_authentication_is_required_by_default_off_loopback():
    far = ReceiverConfig(listen=("192.0.2.10", 9870))  # never bound: the policy is decided before any socket exists
    assert far.resolved_require_auth() and far.resolved_allowed_hosts() is None
    with pytest.raises(ValueError, match="requires authenticated packets"):
        Receiver(far, FrameBuffer(), kinematics=None)
    near = ReceiverConfig(listen=("127.0.0.1", 0))
    assert not near.resolved_require_auth() and near.resolved_allowed_hosts() == {"127.0.0.1", "::1"}
    assert ReceiverConfig(listen=("127.0.0.1", 0), key=KEY).resolved_require_auth()
