"""A fixed-rate loop clock with absolute deadlines, and the real-time settings a Python process can take.

`FixedRateClock.wait()` returns at the next deadline start + k * period on the monotonic clock:
it sleeps until `spin_s` before the deadline, then spins, so the wake-up does not depend on the
kernel's timer slack or the sleep's overshoot. Deadlines never drift with the loop's own work;
a tick that wakes more than a period late is an overrun and the missed deadlines are skipped
(no burst of catch-up ticks).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import logging
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from omniclone.runtime.clock import monotonic_ns

logger = logging.getLogger(__name__)

DEFAULT_SPIN_S: float = 0.0008
_PR_SET_TIMERSLACK = 29


@dataclass(frozen=True)
class Tick:
    index: int  # deadline number since the start
    deadline_ns: int
    woke_ns: int
    missed: int  # deadlines skipped before this one (0 unless overrun)

    @property
    def lateness_ns(self) -> int:
        return self.woke_ns - self.deadline_ns


class FixedRateClock:
    """Wakes a loop at start + k * period (absolute deadlines on the monotonic clock)."""

    def __init__(self, rate_hz: float, *, spin_s: float = DEFAULT_SPIN_S, start_ns: int | None = None) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate must be positive, got {rate_hz} Hz")
        self.period_ns = int(round(1e9 / rate_hz))
        self.spin_ns = int(spin_s * 1e9)
        self.start_ns = monotonic_ns() + self.period_ns if start_ns is None else start_ns
        self.index = 0
        self.realtime = True
        self.overruns = 0  # ticks that woke a full period or more late
        self.missed = 0  # deadlines skipped in all

    def shift(self, ns: int) -> None:
        """Move every future deadline by `ns` (negative: earlier); a phase change, not a rate change."""
        self.start_ns += int(ns)

    def tick_done(self, tick: Tick, done_ns: int) -> None:
        """Deadlines are absolute: the work's end changes none of them."""

    def wait(self) -> Tick:
        """Block until the next deadline; returns it with the actual wake time."""
        deadline = self.start_ns + self.index * self.period_ns
        now = monotonic_ns()
        remaining = deadline - now - self.spin_ns
        if remaining > 0:
            time.sleep(remaining * 1e-9)
        now = monotonic_ns()
        while now < deadline:
            now = monotonic_ns()
        missed = 0
        index = self.index
        late = now - deadline
        if late >= self.period_ns:  # overrun: this tick stands for the latest deadline passed, the others are skipped
            missed = late // self.period_ns
            deadline += missed * self.period_ns
            index += missed
            self.overruns += 1
            self.missed += missed
        tick = Tick(index, deadline, now, missed)
        self.index = index + 1
        return tick


def set_timer_slack(ns: int = 1) -> bool:
    """Shrink this thread's timer slack (Linux: 50 us by default) so sleeps end closer to their deadline."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(ns), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def current_scheduling() -> tuple[int, int] | None:
    """The calling thread's scheduling policy and priority (None where the platform has none), to restore later."""
    if not hasattr(os, "sched_getscheduler"):
        return None
    return os.sched_getscheduler(0), os.sched_getparam(0).sched_priority


def restore_scheduling(saved: tuple[int, int] | None) -> None:
    """Put the calling thread back under `saved` (from `current_scheduling`).

    A real-time loop run on a program's main thread must give SCHED_FIFO back when it ends:
    processes started from that thread later (a training run) would inherit it and hog a core.
    """
    if saved is None or current_scheduling() == saved:
        return
    try:
        os.sched_setscheduler(0, saved[0], os.sched_param(saved[1]))
    except OSError:
        pass  # going back to normal scheduling is always allowed; anything else was allowed when saved


def set_realtime_priority(priority: int = 50) -> str:
    """Put the calling thread under SCHED_FIFO at `priority` if the system permits; returns what happened."""
    if not hasattr(os, "sched_setscheduler"):
        return "real-time scheduling is not available on this platform"
    try:
        top = os.sched_get_priority_max(os.SCHED_FIFO)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(min(priority, top)))
    except PermissionError:
        return "SCHED_FIFO not permitted (needs CAP_SYS_NICE or an rtprio limit); running at normal priority"
    except OSError as exc:
        return f"SCHED_FIFO refused ({exc.strerror}); running at normal priority"
    return f"SCHED_FIFO priority {min(priority, top)}"


def raise_thread_priority(priority: int, name: str) -> bool:
    """SCHED_FIFO `priority` for the calling thread when the OS allows it (root or CAP_SYS_NICE); True if it took."""
    if priority <= 0:
        return False
    outcome = set_realtime_priority(priority)
    if not outcome.startswith("SCHED_FIFO"):
        logger.info("omniclone: %s thread keeps normal priority (%s)", name, outcome)
        return False
    return True


class SlewedClock:
    """Ticks one period apart on the monotonic clock, each next period stretched by `slew()` (0: exactly one period).

    `omniclone_g1`'s clock: LeRobot's caller runs slightly slower than 50 Hz, so while samples pile up
    the robot's ticks are stretched (`control_loop`). A tick that ends more than a period behind
    re-anchors the schedule at now (no burst of catch-up ticks). With `sleep=False` it never waits
    (ticks run as fast as the work allows, their deadlines still one period apart).
    """

    def __init__(self, rate_hz: float, *, slew: Callable[[], float] = lambda: 0.0, sleep: bool = True) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate must be positive, got {rate_hz} Hz")
        self.period_ns = int(round(1e9 / rate_hz))
        self.slew = slew
        self.sleep = sleep
        self.realtime = sleep
        self.start_ns: int | None = None
        self._next_ns = 0
        self.index = 0
        self.slewed_ticks = 0

    def wait(self) -> Tick:
        now = monotonic_ns()
        if self.start_ns is None:
            self.start_ns = self._next_ns = now
        if self.sleep and self._next_ns > now:
            time.sleep((self._next_ns - now) * 1e-9)
            now = monotonic_ns()
        tick = Tick(self.index, self._next_ns, now, 0)
        self.index += 1
        return tick

    def tick_done(self, tick: Tick, done_ns: int) -> None:
        slew = self.slew()
        self.slewed_ticks += slew > 0
        self._next_ns += int(self.period_ns * (1.0 + slew))
        now = monotonic_ns()
        if self.sleep and now > self._next_ns + self.period_ns:
            self._next_ns = now  # fell more than a period behind: re-anchor, never burst


class CallerPaced:
    """A loop paced by its caller, not a clock: a tick whenever `ready()` says so (it may block a while), else none.

    `omniclone_g1`'s lock-step: a tick runs only while few samples wait for the caller, so simulated time
    advances exactly one tick per sample taken. Its ticks have no deadlines (`realtime` False)."""

    realtime = False

    def __init__(self, rate_hz: float, ready: Callable[[], bool]) -> None:
        self.period_ns = int(round(1e9 / rate_hz))
        self.ready = ready
        self.start_ns: int | None = None
        self.index = 0

    def wait(self) -> Tick | None:
        if not self.ready():
            return None
        now = monotonic_ns()
        if self.start_ns is None:
            self.start_ns = now
        tick = Tick(self.index, now, now, 0)
        self.index += 1
        return tick

    def tick_done(self, tick: Tick, done_ns: int) -> None:
        pass


@contextmanager
def loop_thread(priority: int, switch_interval_s: float | None, name: str) -> Iterator[str]:
    """The calling thread set up for a control loop: SCHED_FIFO `priority` where permitted (0: normal), 1 ns timer
    slack, CPython's GIL hand-over every `switch_interval_s`; all given back on exit. Yields what the priority became."""
    saved = current_scheduling()
    outcome = "normal priority"
    if priority > 0:
        outcome = set_realtime_priority(priority)
        if not outcome.startswith("SCHED_FIFO"):
            logger.info("omniclone: %s thread keeps normal priority (%s)", name, outcome)
    set_timer_slack(1)
    old_interval = sys.getswitchinterval()
    if switch_interval_s:
        sys.setswitchinterval(switch_interval_s)
    try:
        yield outcome
    finally:
        sys.setswitchinterval(old_interval)
        restore_scheduling(saved)


@contextmanager
def frozen_heap() -> Iterator[None]:
    """Everything built so far is permanent while the loop runs: the garbage collector's pauses stay short.

    No full collection first: with torch loaded it holds the GIL for ~100 ms, which the DDS threads of a
    connected unitree back-end see as a stale robot (it damps)."""
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()
