"""The receiving end of the stream: a UDP socket thread that validates, authenticates and orders packets.

Every datagram is counted under exactly one outcome — accepted, or refused for its source
address, a wire reason (size, magic, version, kind, flags, bad_tag, unauthenticated, nonfinite,
range), its timestamps (timestamp) or its sequence (duplicate, out_of_order, old_session, jump,
busy) — so the counters always add up to what arrived. The tag is checked before anything else
is looked at, and a refused datagram changes no state but the counters (`sequence.py` says why
no single datagram can lock out a later honest sender). Accepted frames get velocities and body poses filled in where the sender left
them out, and go into the `FrameBuffer`.
"""

from __future__ import annotations

import socket
import struct
import sys
import threading
from collections import Counter
from dataclasses import dataclass, field

from omniclone.teleop import sequence as seq
from omniclone.teleop.address import DEFAULT_PORT, LOOPBACK_HOST, family_of, format_endpoint, is_loopback
from omniclone.runtime.frame_buffer import FrameBuffer, FrameStamps
from omniclone.runtime.clock import ClockMap, clock_domain_id, monotonic_ns, realtime_to_monotonic_ns
from omniclone.runtime.rate import set_realtime_priority
from omniclone.embodiment.frame_kinematics import FrameKinematics
from omniclone.runtime.reference import estimate_velocities
from omniclone.teleop.wire import REASONS, WireError, decode

# Linux socket options for kernel receive timestamps (CLOCK_REALTIME, struct timespec); Python does not name them.
_SO_TIMESTAMPNS = 35
_SCM_TIMESTAMPNS = 35
_TIMESPEC = struct.Struct("@qq")
RECEIVE_BYTES = 65535  # read whole datagrams, so oversized ones are seen at their real size

TIMESTAMP = "timestamp"  # capture stamp implausibly far from its arrival (same clock) or from the session's clock mapping
SEQUENCE_OUTCOMES: tuple[str, ...] = seq.OUTCOMES + (TIMESTAMP,)
MAX_STAMP_SKEW_S: float = 10.0  # how far a capture stamp may sit from where its arrival puts it


@dataclass
class ReceiverConfig:
    """Where to listen and whom to believe."""

    listen: tuple[str, int] = (LOOPBACK_HOST, DEFAULT_PORT)
    key: bytes | None = None
    require_auth: bool | None = None  # None: required when a key is given or the listen address is not loopback
    allowed_hosts: tuple[str, ...] | None = None  # None: loopback only when listening on loopback, else any host
    fill_bodies: bool = True  # compute body poses by FK for frames sent without them
    estimate_velocities: bool = True  # difference consecutive frames sent without velocities
    receive_buffer_bytes: int = 1 << 20
    realtime_priority: int | None = None  # SCHED_FIFO priority for the receiving thread, where permitted
    sequence_policy: seq.SequencePolicy = field(default_factory=seq.SequencePolicy)  # jump bounds, session takeover

    def resolved_require_auth(self) -> bool:
        if self.require_auth is not None:
            return self.require_auth
        return self.key is not None or not is_loopback(self.listen[0])

    def resolved_allowed_hosts(self) -> frozenset[str] | None:
        if self.allowed_hosts is not None:
            return frozenset(self.allowed_hosts)
        return frozenset({"127.0.0.1", "::1"}) if is_loopback(self.listen[0]) else None


@dataclass
class ReceiverCounters:
    datagrams: int = 0
    bytes: int = 0
    accepted: int = 0
    address: int = 0  # from a host that is not allowed
    sessions: int = 0  # sender sessions seen (restarts)
    # every key exists from the start, so other threads can read the counters while this one counts
    wire: Counter = field(default_factory=lambda: Counter({r: 0 for r in REASONS + ("internal",)}))  # refused by the wire format
    sequence: Counter = field(default_factory=lambda: Counter({s: 0 for s in SEQUENCE_OUTCOMES}))  # refused by sequence

    @property
    def rejected(self) -> int:
        return self.address + sum(self.wire.values()) + sum(self.sequence.values())

    def as_dict(self) -> dict:
        return {
            "datagrams": self.datagrams,
            "bytes": self.bytes,
            "accepted": self.accepted,
            "rejected": self.rejected,
            "address": self.address,
            "sessions": self.sessions,
            **{f"wire_{r}": self.wire.get(r, 0) for r in REASONS + ("internal",)},
            **{s: self.sequence.get(s, 0) for s in SEQUENCE_OUTCOMES},
        }


class Receiver:
    """UDP receiver thread feeding a `FrameBuffer`."""

    def __init__(self, config: ReceiverConfig, buffer: FrameBuffer, kinematics: FrameKinematics | None = None) -> None:
        """`kinematics` fills body poses on this receiver's thread: give it one no other thread uses."""
        self.config = config
        self.buffer = buffer
        self.require_auth = config.resolved_require_auth()
        if self.require_auth and config.key is None:
            raise ValueError(
                f"listening on {format_endpoint(config.listen)} requires authenticated packets but no key was given "
                "(pass --key-file, or --insecure to accept unauthenticated packets from the network)"
            )
        self.allowed_hosts = config.resolved_allowed_hosts()
        self.kinematics = kinematics if kinematics is not None or not config.fill_bodies else FrameKinematics()
        self.counters = ReceiverCounters()
        self.clock = ClockMap()
        self.sequences = seq.SequenceFilter(policy=config.sequence_policy)
        self.last_accepted_ns: int | None = None
        self.last_error: str = ""
        self._previous = None
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._kernel_stamps = False
        self._bound = config.listen
        self.priority = "normal priority"

    # -- socket ----------------------------------------------------------------------------------------

    def open(self) -> tuple[str, int]:
        """Bind the socket; returns the address bound (port 0 picks a free one)."""
        host, port = self.config.listen
        sock = socket.socket(family_of(host), socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, self.config.receive_buffer_bytes)
        if sys.platform.startswith("linux"):
            try:
                sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
                self._kernel_stamps = True
            except OSError:
                self._kernel_stamps = False
        try:
            sock.bind((host, port))
        except OSError as exc:
            sock.close()
            raise OSError(f"cannot listen on {format_endpoint((host, port))}: {exc.strerror}") from None
        sock.settimeout(0.1)
        self._sock = sock
        self._bound = self.address
        return self._bound

    @property
    def address(self) -> tuple[str, int]:
        """The address bound (the configured one before `open`, the last bound one after `stop`)."""
        if self._sock is None:
            return self._bound
        name = self._sock.getsockname()
        return str(name[0]), int(name[1])

    def start(self) -> None:
        if self._sock is None:
            self.open()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="teleop-receiver", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def _run(self) -> None:
        sock = self._sock
        assert sock is not None
        if self.config.realtime_priority is not None:
            self.priority = set_realtime_priority(self.config.realtime_priority)
        anc_size = socket.CMSG_SPACE(_TIMESPEC.size) if self._kernel_stamps else 0
        while not self._stop.is_set():
            try:
                data, ancillary, _, source = sock.recvmsg(RECEIVE_BYTES, anc_size)
            except TimeoutError:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                continue
            received = monotonic_ns()
            arrival = received
            for level, kind, value in ancillary:
                if level == socket.SOL_SOCKET and kind == _SCM_TIMESTAMPNS and len(value) >= _TIMESPEC.size:
                    sec, nsec = _TIMESPEC.unpack_from(value)
                    kernel = realtime_to_monotonic_ns(sec * 1_000_000_000 + nsec)
                    if received - 1_000_000_000 < kernel <= received:
                        arrival = kernel
            try:
                self.handle(data, source, arrival, received)
            except Exception as exc:  # noqa: BLE001 - the stream must survive anything one datagram does
                self.counters.wire["internal"] += 1
                self.last_error = f"internal error on a datagram: {exc!r}"

    # -- one datagram ------------------------------------------------------------------------------------

    def handle(self, data: bytes, source: tuple, arrival_ns: int, received_ns: int | None = None) -> str:
        """Check one datagram and queue its frame; returns "accept" or the reason it was refused."""
        c = self.counters
        c.datagrams += 1
        c.bytes += len(data)
        host = str(source[0])
        if self.allowed_hosts is not None and host not in self.allowed_hosts:
            c.address += 1
            self.last_error = f"packet from {host}, which is not an allowed sender"
            return "address"
        try:
            packet = decode(data, key=self.config.key, require_auth=self.require_auth)
        except WireError as exc:
            c.wire[exc.reason] += 1
            self.last_error = f"from {host}: {exc}"
            return exc.reason
        meta = packet.meta
        new_session = meta.session != self.sequences.session
        if not self._plausible_stamps(meta, arrival_ns, new_session):
            c.sequence[TIMESTAMP] += 1
            self.last_error = f"from {host}: capture stamp {meta.t_capture_ns} ns is more than {MAX_STAMP_SKEW_S:g} s from its arrival"
            return TIMESTAMP
        verdict = self.sequences.check(meta.session, meta.sequence, arrival_ns)
        if verdict != seq.ACCEPT:
            c.sequence[verdict] += 1
            if verdict in (seq.JUMP, seq.BUSY):
                self.last_error = f"from {host}: session {meta.session:08x} sequence {meta.sequence}: {verdict}"
            return verdict
        if new_session:
            c.sessions += 1
            self.clock.reset()
            self.buffer.clear()
            self._previous = None
        self.clock.observe(meta.clock_id, meta.t_capture_ns, arrival_ns)
        frame = packet.frame
        if not packet.has_velocities and self.config.estimate_velocities:
            estimate_velocities(frame, self._previous)
        if frame.body_pos is None and self.kinematics is not None:
            self.kinematics.fill_bodies(frame)
        self._previous = frame
        clock = self.clock
        stamps = FrameStamps(
            capture=clock.account_local(meta.t_capture_ns),
            retargeted=clock.account_local(meta.t_retargeted_ns),
            sent=clock.account_local(meta.t_sent_ns),
            arrival=arrival_ns,
            received=received_ns if received_ns is not None else arrival_ns,
            same_clock=clock.same_domain,
        )
        stamps.buffered = monotonic_ns()
        self.buffer.push(meta.sequence, meta.session, frame, clock.schedule_local(meta.t_capture_ns), stamps)
        c.accepted += 1
        self.last_accepted_ns = arrival_ns
        return seq.ACCEPT

    def _plausible_stamps(self, meta, arrival_ns: int, new_session: bool) -> bool:
        """On this machine's clock, capture must be near arrival; from another machine, near the session's mapping."""
        skew = MAX_STAMP_SKEW_S * 1e9
        if meta.clock_id == clock_domain_id():
            return abs(arrival_ns - meta.t_capture_ns) <= skew
        if new_session or not self.clock.ready:
            return True  # a new session's clock is unknown until its first frame
        return abs(arrival_ns - meta.t_capture_ns - self.clock.offset_ns) <= skew
