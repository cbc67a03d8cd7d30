"""The 50 Hz control thread of `omniclone_g1`, and the queue of per-tick samples it produces.

Every tick (20 ms of robot clock): read the state, take the command in force (`CommandBuffer`),
run the `Controller`, clamp the PD targets (`TargetLimits`), write them, and queue a `TickSample`
(state, hands and command of that instant). The caller (LeRobot's record/replay/teleoperate loop)
takes samples in tick order with `SampleQueue.next`, so consecutive observations are exactly one
tick apart, whatever rate the caller runs at:

- a caller slightly slower than 50 Hz (LeRobot's loops overshoot each 20 ms sleep by ~0.1 ms,
  and wait whenever the camera is late) would build an ever-growing backlog; while a caller is
  active and complete samples pile up, the tick period is stretched in proportion to the backlog,
  up to the back-end's `max_clock_slew` (hardware 1 %; the simulator, whose clock is simulation
  time, up to 4x slower: on a starved CPU it slows down rather than skip ticks) — every tick stays
  exactly 20 ms of robot time;
- a caller that pauses for more than `restart_gap_s` (saving an episode) restarts at the newest
  complete sample (the samples it skipped are counted apart);
- a caller too slow to follow loses the oldest samples beyond `max_backlog` (counted).

Deadline: tick k must finish before tick k+1 is due; a later finish is a deadline miss.

Lock-step (`lockstep=True`, the sim back-end's `--robot.sim_clock=lockstep`): no wall clock at all.
The loop runs a tick whenever fewer than `LOCKSTEP_AHEAD` samples wait for the caller, and waits
otherwise, so simulated time advances exactly one tick per sample taken and no sample is ever
dropped or skipped, whatever the CPU load: a dataset gets one row per tick of its episode. The few
ticks of look-ahead let the head camera capture the frame after each sample's instant.

Episode reset (`request_reset`): between two ticks the back-end is put into a new pose (the sim
back-end's `reset_pose`), the queued samples are discarded and the controller restarts, so the
next sample the caller takes is the first of the new pose.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from omniclone.runtime.backend import RobotBackend
from omniclone.collect.commands import CommandBuffer
from omniclone.collect.layout import Command
from omniclone.runtime.safety import TargetLimits, Targets
from omniclone.controller.base import Controller
from omniclone.embodiment.state import RobotState
from omniclone.embodiment.timing import POLICY_DT
from omniclone.motion.frame import ReferenceFrame
from omniclone.runtime.rate import raise_thread_priority

logger = logging.getLogger(__name__)

DEFAULT_MAX_SLEW: float = 0.01  # hardware: at most 1 % longer ticks while a caller catches up
LOCKSTEP_AHEAD: int = 3  # lock-step: ticks the loop may run ahead of the caller (covers one 30 Hz camera period)
MAX_CONSECUTIVE_ERRORS: int = 5


@dataclass
class TickSample:
    index: int
    time: float  # robot clock (s)
    state: RobotState
    hands: np.ndarray  # (12,)
    command: Command  # the command tracked at this tick
    mode: str  # "track" or "hold"


class SampleQueue:
    """Tick samples waiting for the caller, oldest first; thread-safe."""

    def __init__(self, max_backlog: int = 25, restart_gap_s: float = 0.25, lockstep: bool = False) -> None:
        self.max_backlog = max_backlog
        self.restart_gap_s = restart_gap_s
        self.lockstep = lockstep  # never drop or skip: the loop waits for the caller instead
        self._items: collections.deque[TickSample] = collections.deque()
        self._cond = threading.Condition()
        self._last_get = -np.inf
        self.dropped = 0  # discarded while the caller was consuming: gaps in its stream
        self.skipped = 0  # discarded when the caller came back from a pause (before its next stream)
        self.restarts = 0
        self.returned = 0
        self._closed = False

    def push(self, sample: TickSample) -> None:
        with self._cond:
            self._items.append(sample)
            while len(self._items) > 4 * self.max_backlog + 50:  # nobody is reading: keep memory bounded
                self._items.popleft()
            self._cond.notify_all()

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def clear(self) -> int:
        """Discard every queued sample (an episode reset); returns how many."""
        with self._cond:
            n = len(self._items)
            self._items.clear()
            self._cond.notify_all()
            return n

    def wait_for_room(self, limit: int, wake: Callable[[], bool], timeout: float = 0.1) -> bool:
        """Lock-step: block until fewer than `limit` samples wait (True), or `wake()` holds or the timeout passes."""
        with self._cond:
            return self._cond.wait_for(lambda: len(self._items) < limit or self._closed or wake(), timeout) and len(self._items) < limit

    def wake(self) -> None:
        with self._cond:
            self._cond.notify_all()

    def consumer_active(self) -> bool:
        return time.perf_counter() - self._last_get < self.restart_gap_s

    def complete_backlog(self, complete_until: float | None) -> int:
        """How many queued samples are complete (their image exists: time <= complete_until)."""
        with self._cond:
            if complete_until is None:
                return len(self._items)
            return sum(1 for s in self._items if s.time <= complete_until)

    def next(self, timeout: float, complete_until: Callable[[], float | None]) -> TickSample | None:
        """The next sample in tick order (None on timeout). `complete_until()` is the newest time with an image."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._items or self._closed, timeout) or self._closed:
                return None
            now = time.perf_counter()
            done = complete_until()
            complete = [s for s in self._items if done is None or s.time <= done]
            if self.lockstep:
                pass  # every sample, in order: the loop waited for this caller
            elif now - self._last_get > self.restart_gap_s and self.returned:
                if complete:  # the caller paused: start again at the newest complete sample
                    while self._items[0] is not complete[-1]:
                        self._items.popleft()
                        self.skipped += 1
                self.restarts += 1
            elif len(complete) > self.max_backlog:
                for _ in range(len(complete) - self.max_backlog):
                    self._items.popleft()
                    self.dropped += 1
            sample = self._items.popleft()
            self._last_get = now
            self.returned += 1
            self._cond.notify_all()  # a lock-step loop waits for the room
        return sample


@dataclass
class LoopStats:
    ticks: int = 0
    deadline_misses: int = 0
    errors: int = 0
    limited_ticks: int = 0  # ticks where a limit changed a target
    max_tick_ms: float = 0.0
    tick_ms: list[float] = field(default_factory=list)
    wake_late_ms: list[float] = field(default_factory=list)
    last_error: str | None = None

    def summary(self) -> dict:
        t = np.asarray(self.tick_ms) if self.tick_ms else np.zeros(1)
        w = np.asarray(self.wake_late_ms) if self.wake_late_ms else np.zeros(1)
        return {
            "ticks": self.ticks,
            "deadline_misses": self.deadline_misses,
            "errors": self.errors,
            "limited_ticks": self.limited_ticks,
            "tick_ms_p50": float(np.percentile(t, 50)),
            "tick_ms_p99": float(np.percentile(t, 99)),
            "tick_ms_max": float(t.max()),
            "wake_late_ms_p99": float(np.percentile(w, 99)),
            "last_error": self.last_error,
        }


class ControlLoop:
    """Runs `controller` on `backend` at 50 Hz in a background thread (see the module docstring)."""

    def __init__(
        self,
        backend: RobotBackend,
        controller: Controller,
        commands: CommandBuffer,
        limits: TargetLimits,
        samples: SampleQueue,
        *,
        period: float = POLICY_DT,
        realtime: bool = True,
        priority: int = 0,
        history: int = 200_000,
        lockstep: bool = False,
    ) -> None:
        self.backend = backend
        self.controller = controller
        self.commands = commands
        self.limits = limits
        self.samples = samples
        self.period = period
        self.lockstep = lockstep
        self.realtime = realtime and not lockstep  # lock-step runs on the caller's pace, never the wall clock
        self.stats = LoopStats()
        self._history = history
        self._stop = threading.Event()
        self._ticking = threading.Event()  # set once the warm-up is done and the timed ticks begin
        self._thread: threading.Thread | None = None
        self.fault: BaseException | None = None
        self.started_wall: float | None = None
        self.slewed_ticks = 0
        self.max_slew = float(getattr(backend, "max_clock_slew", DEFAULT_MAX_SLEW))
        self.priority = priority
        self.priority_set = False
        self.last_tick_time: float | None = None  # robot clock of the latest tick
        self.last_command: Command | None = None  # the command the latest tick tracked
        self._reset_request: Callable[[RobotState, Command | None], ReferenceFrame | None] | None = None
        self._reset_done = threading.Event()
        self._restart_controller = False
        self.resets = 0

    def request_reset(self, make_frame: Callable[[RobotState, Command | None], ReferenceFrame | None], timeout: float = 10.0) -> bool:
        """Between two ticks, reset the back-end to `make_frame(state, latest command)` (see the module docstring).

        Returns once done (False if the loop did not get to it within `timeout`)."""
        if not self.running:
            return False
        self._reset_done.clear()
        self._reset_request = make_frame
        self.samples.wake()
        return self._reset_done.wait(timeout)

    def _reset(self) -> None:
        make_frame, self._reset_request = self._reset_request, None
        try:
            latest, _ = self.commands.latest()
            self.backend.reset_pose(make_frame(self.backend.read_state(), latest))
            self.samples.clear()
            self._restart_controller = True
            self.resets += 1
        finally:
            self._reset_done.set()

    def start(self, warm_up_timeout_s: float = 30.0) -> None:
        """Start the loop thread; returns once the controller is warmed up and the first tick is due."""
        self._stop.clear()
        self._ticking.clear()
        self._thread = threading.Thread(target=self._run, name="omniclone-control", daemon=True)
        self._thread.start()
        self._ticking.wait(warm_up_timeout_s)

    def _warm_up(self) -> None:
        """One untimed controller call on the current pose: a policy's first run (ONNX session, per-thread FK model)
        takes ~100 ms, which as the first tick would be a deadline miss and cost the robot clock that much."""
        state = self.backend.read_state()
        z3, z29 = np.zeros(3), np.zeros_like(state.joint_pos)
        pose = ReferenceFrame(state.time, np.asarray(state.root_pos, float), np.asarray(state.root_quat, float),
                              np.asarray(state.joint_pos, float), z29, z3, z3)
        window = [pose] * (self.controller.horizon + 1)
        self.controller.reset(state, window)
        self.controller.act(state, window)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        self.samples.close()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _camera_time(self) -> float | None:
        cam = self.backend.camera
        return None if cam is None else (cam.latest_time if cam.latest_time is not None else -np.inf)

    def _run(self) -> None:
        self.priority_set = raise_thread_priority(self.priority, "control")
        try:
            self._warm_up()  # in this thread: what the controller builds per thread (its FK's MjData) is built here
        except Exception as exc:  # noqa: BLE001 - the first real tick reports the same failure
            logger.warning("omniclone_g1: controller warm-up failed: %r", exc)
        self._ticking.set()
        period = self.period
        due = time.perf_counter()
        self.started_wall = due
        consecutive_errors = 0
        k = 0
        while not self._stop.is_set():
            if self._reset_request is not None:
                self._reset()
            if self.lockstep:
                if not self.samples.wait_for_room(LOCKSTEP_AHEAD, lambda: self._stop.is_set() or self._reset_request is not None):
                    continue
            elif self.realtime:
                delay = due - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
            start = time.perf_counter()
            try:
                self._tick(k)
                consecutive_errors = 0
            except Exception as exc:  # a control loop never dies on one bad tick
                self.stats.errors += 1
                self.stats.last_error = repr(exc)
                consecutive_errors += 1
                if consecutive_errors == 1:
                    logger.exception("omniclone_g1: control tick %d failed", k)
                if consecutive_errors >= MAX_CONSECUTIVE_ERRORS:
                    self.fault = exc
                    self.samples.close()
                    return
            end = time.perf_counter()
            st = self.stats
            st.ticks += 1
            tick_ms = 1e3 * (end - start)
            st.max_tick_ms = max(st.max_tick_ms, tick_ms)
            if len(st.tick_ms) < self._history:
                st.tick_ms.append(tick_ms)
                st.wake_late_ms.append(1e3 * max(0.0, start - due))
            if self.realtime and end > due + period:
                st.deadline_misses += 1
            slew = 0.0
            if self.samples.consumer_active() and not self.lockstep:
                extra = self.samples.complete_backlog(self._camera_time()) - 2  # one camera frame completes up to 2 ticks at once
                slew = self.max_slew * min(1.0, max(0, extra) / 8)
                self.slewed_ticks += slew > 0
            due += period * (1.0 + slew)
            if self.realtime and time.perf_counter() > due + period:
                due = time.perf_counter()  # fell more than a period behind: re-anchor, never burst
            k += 1

    def _tick(self, k: int) -> None:
        backend = self.backend
        state = backend.read_state()
        self.last_tick_time = state.time
        hands = backend.read_hands()
        command, reference = self.commands.reference_at(state.time, self.period, state)
        window = [reference] * (self.controller.horizon + 1)
        if k == 0 or self._restart_controller:
            self.controller.reset(state, window)
            self._restart_controller = False
        action = self.controller.act(state, window)
        head = action.head_targets if action.head_targets is not None else command.head_pos
        hand = action.hand_targets if action.hand_targets is not None else command.hand_pos
        targets, report = self.limits.apply(Targets(action.joint_targets, np.asarray(head, float), np.asarray(hand, float)), state.joint_pos)
        backend.write_targets(targets)
        if report.any:
            self.stats.limited_ticks += 1
        self.last_command = command
        self.samples.push(TickSample(k, state.time, state, hands, command, self.commands.mode))
