"""The sending end: number, stamp, encode, sign and send reference frames; and the real-time sending loop."""

from __future__ import annotations

import secrets
import socket
import time
from dataclasses import dataclass

from omniclone.motion.frame import ReferenceFrame
from omniclone.teleop.address import family_of, format_endpoint
from omniclone.runtime.clock import clock_domain_id, monotonic_ns
from omniclone.runtime.rate import FixedRateClock, current_scheduling, restore_scheduling, set_realtime_priority, set_timer_slack
from omniclone.teleop.sources import ReferenceSource
from omniclone.teleop.wire import PacketMeta, encode


class Sender:
    """A UDP sender of reference frames, one session (random id) per instance.

    Sequence numbers start at the wall clock in microseconds, so a restarted sender continues
    above its previous run and the receiver's replay protection accepts it.
    """

    def __init__(
        self,
        to: tuple[str, int],
        *,
        key: bytes | None = None,
        bind: str | None = None,
        velocities: bool = True,
        bodies: bool = True,
        session: int | None = None,
        first_sequence: int | None = None,
    ) -> None:
        self.to = to
        self.key = key
        self.velocities = velocities
        self.bodies = bodies
        self.session = session if session is not None else secrets.randbits(32)
        self.sequence = first_sequence if first_sequence is not None else time.time_ns() // 1000
        self.clock_id = clock_domain_id()
        self.sent = 0
        self.errors = 0
        self.last_error = ""
        self.sock = socket.socket(family_of(to[0]), socket.SOCK_DGRAM)
        if bind is not None:
            self.sock.bind((bind, 0))

    def send(self, frame: ReferenceFrame, t_capture_ns: int, t_retargeted_ns: int | None = None) -> bytes:
        """Send one frame now; returns the datagram (so tests and tools can see exactly what went out)."""
        t_sent = monotonic_ns()
        meta = PacketMeta(self.session, self.clock_id, self.sequence, t_capture_ns, t_retargeted_ns or t_capture_ns, t_sent)
        data = encode(frame, meta, key=self.key, velocities=self.velocities, bodies=self.bodies)
        self.sequence += 1
        try:
            self.sock.sendto(data, self.to)
            self.sent += 1
        except OSError as exc:  # e.g. ECONNREFUSED echoed from an earlier datagram: keep streaming
            self.errors += 1
            self.last_error = f"sending to {format_endpoint(self.to)}: {exc.strerror}"
        return data

    def close(self) -> None:
        self.sock.close()


@dataclass
class SendReport:
    frames: int
    seconds: float
    overruns: int
    send_errors: int
    last_error: str
    priority: str = "normal priority"


def stream(
    source: ReferenceSource,
    sender: Sender,
    *,
    rate_hz: float,
    duration_s: float | None = None,
    stop=None,
    progress=None,
    first_deadline_ns: int | None = None,
    realtime: bool = False,
) -> SendReport:
    """Send the source's frames in real time at `rate_hz` until it ends, `duration_s` passes or `stop` is set.

    With `realtime`, the calling thread runs under SCHED_FIFO where permitted, and gets its previous
    scheduling back when sending ends.
    """
    saved_scheduling = current_scheduling()
    priority = set_realtime_priority() if realtime else "normal priority"
    set_timer_slack(1)
    clock = FixedRateClock(rate_hz, start_ns=first_deadline_ns)
    end = clock.start_ns + int(duration_s * 1e9) if duration_s is not None else None
    frames = 0
    try:
        while not (stop is not None and stop.is_set()):
            tick = clock.wait()
            if end is not None and tick.deadline_ns >= end:
                break
            sample = source.next_frame(tick.woke_ns)
            if sample is None:
                if source.finished:
                    break
                continue
            sender.send(sample.frame, sample.capture_ns, sample.retargeted_ns)
            frames += 1
            if progress is not None:
                progress(frames)
    finally:
        source.close()
        restore_scheduling(saved_scheduling)
    seconds = (monotonic_ns() - clock.start_ns) / 1e9
    return SendReport(frames, seconds, clock.overruns, sender.errors, sender.last_error, priority)
