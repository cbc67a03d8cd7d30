"""Clocks of the teleoperation pipeline: one monotonic clock, clock domains, sender-to-receiver mapping.

Every timestamp is `time.monotonic_ns()` (CLOCK_MONOTONIC on Linux). Processes on the same
kernel share that clock, identified by the kernel's boot id, so on one machine stage latencies
across sender and receiver are exact. Across machines the receiver maps the sender's clock
with a running minimum of (arrival - sender time): that offset includes the fastest path's
one-way delay, so cross-machine latencies are lower bounds and are reported as estimated.
"""

from __future__ import annotations

import hashlib
import time
import uuid
from collections import deque
from functools import lru_cache

monotonic_ns = time.monotonic_ns


def robot_time_ns(state) -> int:
    """A `RobotState`'s own clock in ns (simulation time, or the robot's since connect): what ramps of the robot's motion run on."""
    return int(round(float(state.time) * 1e9))


@lru_cache(maxsize=1)
def clock_domain_id() -> int:
    """A 32-bit id shared by every process whose monotonic clock is this one (the kernel boot id's hash)."""
    try:
        with open("/proc/sys/kernel/random/boot_id", "rb") as f:
            seed = f.read().strip()
    except OSError:
        seed = uuid.uuid4().bytes  # no shared id: every process is its own domain, latencies get estimated
    return int.from_bytes(hashlib.sha256(b"omniclone-monotonic:" + seed).digest()[:4], "little") or 1


def realtime_to_monotonic_ns(realtime_ns: int) -> int:
    """A CLOCK_REALTIME instant (a kernel packet timestamp) on the monotonic clock, to about a microsecond."""
    return realtime_ns - (time.time_ns() - time.monotonic_ns())


class ClockMap:
    """Maps a sender's monotonic timestamps onto this host's monotonic clock.

    `offset_ns` is the minimum of (local arrival - sender stamp) over the last `window_s`
    seconds: the sender's clock plus the fastest path seen. The window lets it follow the slow
    drift between two crystals.
    """

    def __init__(self, window_s: float = 10.0) -> None:
        self.window_ns = int(window_s * 1e9)
        self._samples: deque[tuple[int, int]] = deque()  # (local_ns, delta), deltas increasing
        self.same_domain = False

    def reset(self) -> None:
        self._samples.clear()
        self.same_domain = False

    def observe(self, clock_id: int, sender_ns: int, local_ns: int) -> None:
        self.same_domain = clock_id == clock_domain_id()
        delta = local_ns - sender_ns
        samples = self._samples
        while samples and samples[-1][1] >= delta:
            samples.pop()
        samples.append((local_ns, delta))
        while samples[0][0] < local_ns - self.window_ns:
            samples.popleft()

    @property
    def ready(self) -> bool:
        return bool(self._samples)

    @property
    def offset_ns(self) -> int:
        """local = sender + offset, for the fastest path (0 before any sample)."""
        return self._samples[0][1] if self._samples else 0

    def schedule_local(self, sender_ns: int) -> int:
        """Where a sender instant falls on this clock for scheduling (fastest-path mapping)."""
        return sender_ns + self.offset_ns

    def account_local(self, sender_ns: int) -> int:
        """Where a sender instant falls on this clock for latency accounting (exact on one machine)."""
        return sender_ns if self.same_domain else sender_ns + self.offset_ns
