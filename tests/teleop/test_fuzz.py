"""No datagram locks the receiver: after thousands of random and extreme packets (signed or not), a real
`omniclone teleop send` is accepted within 0.5 s, and every one of its frames after that."""

import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from omniclone.motion import save_motion
from omniclone.teleop import sequence as seq
from omniclone.runtime.frame_buffer import FrameBuffer
from omniclone.runtime.clock import clock_domain_id
from omniclone.teleop.receiver import Receiver, ReceiverConfig
from omniclone.teleop.wire import PacketMeta, encode
from tests.helpers import swaying_clip

KEY = bytes(range(32))
U64, I64 = 2**64 - 1, 2**63 - 1
HOG = 0xFFFFFFFE  # a session the fuzz does not use
PROBE = 0x7E570000  # the directed probes' sessions (this one and the next)


class LoggingReceiver(Receiver):
    """Remembers (arrival, session, outcome) of every datagram."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.log: list[tuple[int, int | None, str]] = []

    def handle(self, data, source, arrival_ns, received_ns=None):
        verdict = super().handle(data, source, arrival_ns, received_ns)
        session = int.from_bytes(bytes(data[8:12]), "little") if len(data) >= 12 else None
        self.log.append((arrival_ns, session, verdict))
        return verdict


def _fuzz(rng, frames, key):
    """Random bytes, corrupted packets, and well-formed packets with extreme session, sequence and timestamp values."""
    extreme_seq = [0, 1, 2**32, 2**63, U64 - 1, U64, int(time.time_ns() // 1000) + 10**12]
    extreme_session = [0, 1, 0xFFFFFFFF, 0x80000000]
    extreme_t = [-(2**63), -1, 0, I64, time.monotonic_ns() + 10**15, time.monotonic_ns() - 10**15, time.monotonic_ns()]
    keys = [None, bytes(32)] + ([key] if key is not None else [])  # unsigned, a wrong key, and (with a key) validly signed
    out, last_session = [], 0
    for i in range(3000):
        kind = i % 4
        if kind == 0:
            out.append(rng.bytes(int(rng.integers(0, 1400))))
            continue
        r = rng.random()
        session = int(rng.choice(extreme_session)) if r < 0.4 else last_session if r < 0.7 else int(rng.integers(0, 2**32))
        last_session = session
        sequence = int(rng.choice(np.array(extreme_seq, dtype=object))) if rng.random() < 0.7 else int(rng.integers(0, 2**63)) * 2
        t = int(rng.choice(np.array(extreme_t, dtype=object)))
        clock = clock_domain_id() if rng.random() < 0.5 else int(rng.integers(0, 2**32))
        meta = PacketMeta(session, clock, min(sequence, U64), t, t + int(rng.integers(0, 2**33)), t + int(rng.integers(0, 2**34)))
        data = bytearray(encode(frames[i % len(frames)], meta, key=keys[int(rng.integers(0, len(keys)))], bodies=bool(rng.random() < 0.3)))
        if kind == 3:  # flip a few bits anywhere
            for _ in range(int(rng.integers(1, 4))):
                data[int(rng.integers(0, len(data)))] ^= 1 << int(rng.integers(0, 8))
        out.append(bytes(data))
    return out


def _probes(frame, key) -> list[bytes]:
    """Directed packets after the fuzz: each sequence refusal the test counts happens whatever the random part held
    (signed, only a third of the fuzz's packets pass the tag check, and one with an extreme sequence number can leave
    its session unable to jump)."""
    now = time.monotonic_ns()
    pkt = lambda session, sequence, t: encode(frame, PacketMeta(session, clock_domain_id(), sequence, t, t, t), key=key)  # noqa: E731
    return [
        pkt(PROBE, 1000, now),  # takes the stream (the fuzz's sessions are silent)
        pkt(PROBE, 1000 + 10**6, now),  # jump
        pkt(PROBE, 1001, now - 10**15),  # a capture stamp 11 days before its arrival
        pkt(PROBE + 1, 5, now),  # busy: the probe session holds the stream
    ]


@pytest.mark.parametrize("key", [None, KEY], ids=["loopback-unsigned", "keyed"])
def test_fuzzed_receiver_accepts_a_valid_sender_within_half_a_second(tmp_path, key):
    clip = swaying_clip(seconds=1.0)
    frames = [clip.frame(i) for i in range(clip.num_frames)]
    rx = LoggingReceiver(ReceiverConfig(listen=("127.0.0.1", 0), key=key), FrameBuffer(depth=2))
    rx.start()
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        addr = rx.address
        datagrams = _fuzz(np.random.default_rng(16), frames, key)
        def settle(n):  # every datagram counted, none dropped by a full socket buffer
            end = time.monotonic() + 30
            while len(rx.log) < n and time.monotonic() < end:
                time.sleep(0.002)
            assert len(rx.log) == n, "the receiver stopped counting datagrams"

        for i, d in enumerate(datagrams):
            raw.sendto(d, addr)
            if i % 100 == 99:
                settle(i + 1)
        settle(len(datagrams))
        time.sleep(0.25)  # the fuzz's own sessions fall silent
        probes = _probes(frames[0], key)
        for d in probes:
            raw.sendto(d, addr)
        settle(len(datagrams) + len(probes))
        assert [v for _, _, v in rx.log[-len(probes):]] == [seq.ACCEPT, seq.JUMP, "timestamp", seq.BUSY]
        time.sleep(0.25)  # the probe session falls silent
        fuzzed = len(rx.log)

        motion = save_motion(clip, tmp_path / "sway.npz")
        cmd = [sys.executable, "-m", "omniclone.cli", "teleop", "send", "--input", str(motion), "--loop", "--to", f"127.0.0.1:{addr[1]}", "--seconds", "1.5", "--quiet"]
        if key is not None:
            (tmp_path / "k").write_text(key.hex())
            cmd += ["--key-file", str(tmp_path / "k")]
        started = threading.Event()

        def hog():  # a session numbering up to 2^64 - 1 holds the stream until the sender starts
            k = 0
            while not started.is_set() and k < 400:
                t = time.monotonic_ns()
                raw.sendto(encode(frames[0], PacketMeta(HOG, clock_domain_id(), U64 - 400 + k, t, t, t), key=key), addr)
                k += 1
                time.sleep(0.01)

        hogging = threading.Thread(target=hog)
        hogging.start()
        send = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert "sending" in send.stdout.readline()  # printed just before its first frame
            started.set()
            hogging.join()
            out, err = send.communicate(timeout=120)
        finally:
            send.kill()
        assert send.returncode == 0, err
        time.sleep(0.1)
    finally:
        raw.close()
        rx.stop()
    c = rx.counters
    assert c.accepted + c.rejected == c.datagrams and c.wire["internal"] == 0, rx.last_error
    assert c.sequence[seq.JUMP] > 0 and c.sequence["timestamp"] > 0 and c.sequence[seq.BUSY] > 0, c.as_dict()
    hogged = [v for i, (_, s, v) in enumerate(rx.log) if i >= fuzzed and s == HOG]
    assert hogged and set(hogged) == {seq.ACCEPT}  # it did hold the stream: the sender had to take it over
    honest = [entry for i, entry in enumerate(rx.log) if i >= fuzzed and entry[1] != HOG]
    assert len(honest) >= 60 and len({s for _, s, _ in honest}) == 1  # 1.5 s at 50 Hz from one session
    first = next(i for i, (_, _, v) in enumerate(honest) if v == seq.ACCEPT)
    waited_s = (honest[first][0] - honest[0][0]) / 1e9
    assert waited_s <= 0.5, f"first frame accepted after {waited_s:.3f} s"
    assert all(v == seq.ACCEPT for _, _, v in honest[first:]), {v for _, _, v in honest[first:]}
    assert all(v == seq.BUSY for _, _, v in honest[:first])  # until the extreme packet's session fell silent
