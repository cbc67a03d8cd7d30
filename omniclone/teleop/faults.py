"""A fault-injecting UDP relay to put between a sender and a receiver: loss, duplication, reordering,
delay and jitter, blackouts, and bursts of garbage and truncated packets — each one counted.

Every injected bad datagram is malformed for certain (wrong magic, wrong version, cut short, NaN
payload or trailing bytes), so a receiver's rejection counters can be checked against the
relay's. Deterministic for a given seed.
"""

from __future__ import annotations

import heapq
import socket
import struct
import threading
from dataclasses import asdict, dataclass, field

import numpy as np

from omniclone.teleop.address import family_of
from omniclone.runtime.clock import monotonic_ns
from omniclone.teleop.wire import HEADER, MAGIC, MAX_PACKET_BYTES, VERSION


@dataclass
class FaultConfig:
    loss: float = 0.0  # probability a packet is dropped
    duplicate: float = 0.0  # probability a packet is sent twice (the copy up to `jitter_s` later)
    reorder: float = 0.0  # probability a packet is held back by `reorder_delay_s` (overtaken by the next ones)
    reorder_delay_s: float = 0.045
    delay_s: float = 0.0  # fixed one-way delay
    jitter_s: float = 0.0  # extra uniform delay in [0, jitter_s]
    garbage_every_s: float = 0.0  # a burst of malformed packets this often (0: never)
    garbage_burst: int = 4  # packets per burst
    blackouts: tuple[tuple[float, float], ...] = ()  # (start_s, end_s) after the first packet: everything dropped
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("loss", "duplicate", "reorder"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"fault {name}: probability {p} outside [0, 1]")
        for name in ("reorder_delay_s", "delay_s", "jitter_s", "garbage_every_s"):
            if getattr(self, name) < 0:
                raise ValueError(f"fault {name} must be >= 0")


@dataclass
class FaultCounters:
    received: int = 0  # real packets from the sender
    forwarded: int = 0  # real packets passed on (copies included)
    dropped: int = 0  # lost at random
    blacked_out: int = 0  # dropped during a blackout
    duplicated: int = 0  # extra copies sent
    reordered: int = 0  # held back to be overtaken
    send_errors: int = 0
    garbage: dict[str, int] = field(default_factory=lambda: {"magic": 0, "version": 0, "truncated": 0, "nonfinite": 0, "oversized": 0})

    @property
    def malformed(self) -> int:
        return sum(self.garbage.values())

    def as_dict(self) -> dict:
        return {**asdict(self), "malformed": self.malformed}


class FaultRelay:
    """Listens on `listen`, forwards to `to` with faults, from one socket thread (ordered by send time)."""

    def __init__(self, to: tuple[str, int], config: FaultConfig, listen: tuple[str, int] = ("127.0.0.1", 0)) -> None:
        self.to = to
        self.config = config
        self.counters = FaultCounters()
        self._rng = np.random.default_rng(config.seed)
        self._sock = socket.socket(family_of(listen[0]), socket.SOCK_DGRAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self._sock.bind(listen)
        self._out = socket.socket(family_of(to[0]), socket.SOCK_DGRAM)
        self._queue: list[tuple[int, int, bytes, bool]] = []  # (send at ns, tie-break, datagram, real)
        self._n = 0
        self._first_ns: int | None = None
        self._last_real: bytes | None = None
        self._next_garbage_ns: int | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def address(self) -> tuple[str, int]:
        name = self._sock.getsockname()
        return str(name[0]), int(name[1])

    def start(self) -> "FaultRelay":
        self._thread = threading.Thread(target=self._run, name="fault-relay", daemon=True)
        self._thread.start()
        return self

    def stop(self, flush: bool = True) -> None:
        """Stop; with `flush`, first deliver what is still queued (delayed packets)."""
        if flush and self._thread is not None:
            deadline = monotonic_ns() + 1_000_000_000
            while self._queue and monotonic_ns() < deadline:
                threading.Event().wait(0.005)
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._sock.close()
        self._out.close()

    def __enter__(self) -> "FaultRelay":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- the relay thread ------------------------------------------------------------------------------

    def _schedule(self, at_ns: int, data: bytes, real: bool = True) -> None:
        self._n += 1
        heapq.heappush(self._queue, (at_ns, self._n, data, real))

    def _delay_ns(self) -> int:
        c = self.config
        return int((c.delay_s + (self._rng.uniform(0.0, c.jitter_s) if c.jitter_s > 0 else 0.0)) * 1e9)

    def _on_packet(self, data: bytes, now: int) -> None:
        c, n, rng = self.config, self.counters, self._rng
        n.received += 1
        if self._first_ns is None:
            self._first_ns = now
            if c.garbage_every_s > 0:
                self._next_garbage_ns = now + int(c.garbage_every_s * 1e9)
        self._last_real = data
        t = (now - self._first_ns) / 1e9
        if any(a <= t < b for a, b in c.blackouts):
            n.blacked_out += 1
            return
        if rng.random() < c.loss:
            n.dropped += 1
            return
        at = now + self._delay_ns()
        if rng.random() < c.reorder:
            n.reordered += 1
            at += int(c.reorder_delay_s * 1e9)
        self._schedule(at, data)
        if rng.random() < c.duplicate:
            n.duplicated += 1
            self._schedule(at + self._delay_ns() + 1, data)

    def _garbage_burst(self, now: int) -> None:
        rng, g = self._rng, self.counters.garbage
        real = self._last_real
        for _ in range(self.config.garbage_burst):
            kinds = ["magic", "version"] + (["truncated", "nonfinite", "oversized"] if real else [])
            kind = kinds[int(rng.integers(len(kinds)))]
            if kind == "magic":
                data = bytearray(rng.integers(0, 256, size=int(rng.integers(1, 1400)), dtype=np.uint8).tobytes())
                data[0] = MAGIC[0] ^ 0xFF  # can never start with the magic
                data = bytes(data)
            elif kind == "version":
                data = bytearray(rng.integers(0, 256, size=int(rng.integers(HEADER.size, MAX_PACKET_BYTES + 1)), dtype=np.uint8).tobytes())  # sized to pass the size check
                data[0:3] = MAGIC + bytes([(VERSION + 1 + int(rng.integers(200))) % 256 or 2])
                data = bytes(data)
            elif kind == "truncated":
                data = real[: int(rng.integers(0, len(real)))]
            elif kind == "nonfinite":
                data = bytearray(real)
                struct.pack_into("<f", data, HEADER.size + 4 * 7, float("nan"))  # the first joint angle
                data = bytes(data)
            else:
                data = real + bytes(int(rng.integers(1, 64)))
            g[kind] += 1
            self._schedule(now, data, real=False)

    def _run(self) -> None:
        sock = self._sock
        while not self._stop.is_set():
            now = monotonic_ns()
            while self._queue and self._queue[0][0] <= now:
                _, _, data, real = heapq.heappop(self._queue)
                try:
                    self._out.sendto(data, self.to)
                    self.counters.forwarded += int(real)
                except OSError:
                    self.counters.send_errors += 1
            if self._next_garbage_ns is not None and now >= self._next_garbage_ns:
                self._garbage_burst(now)
                self._next_garbage_ns += int(self.config.garbage_every_s * 1e9)
                continue
            wake = [self._queue[0][0]] if self._queue else []
            if self._next_garbage_ns is not None:
                wake.append(self._next_garbage_ns)
            timeout = max(0.0, min(wake) - now) / 1e9 if wake else 0.05
            sock.settimeout(min(max(timeout, 1e-4), 0.05))
            try:
                data = sock.recv(65535)
            except (TimeoutError, BlockingIOError):
                continue
            except OSError:
                return
            self._on_packet(data, monotonic_ns())
