"""The 50 Hz control thread of `omniclone_g1`, and the queue of per-tick samples it produces.

Every tick (20 ms of robot clock) is one tick of the runtime's loop kernel (`runtime.loop`): read
the state, take the command in force (`CommandBuffer`, through `CommandReference`), run the
`Controller`, clamp the PD targets (`TargetLimits`), write them; then queue a `TickSample`
(state, hands and command of that instant). Five failing ticks in a row stop the loop (`fault`). The caller (LeRobot's record/replay/teleoperate loop)
takes samples in tick order with `SampleQueue.next`, so consecutive observations are exactly one
tick apart, whatever rate the caller runs at:

- a caller slightly slower than 50 Hz (LeRobot's loops overshoot each 20 ms sleep by ~0.1 ms,
  and wait whenever the camera is late) would build an ever-growing backlog; while a caller is
  active and complete samples pile up, the tick period is stretched in proportion to the backlog,
  up to the back-end's `max_clock_slew` (`runtime.rate.SlewedClock`; hardware 1 %; the simulator, whose clock is simulation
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
ticks of look-ahead let the head camera capture the frame after each sample's instant. A loop that follows
a live stream in lock-step (`FollowedReference` over `StreamReference`) also waits, up to
`LOCKSTEP_FRAME_WAIT_S`, for the stream's next frame before each tick: simulated time then moves with the
stream's frames, not with the wall clock, and a starved sender costs wall time instead of held frames.
After an episode reset the frames queued before it are dropped and the first tick waits up to
`LOCKSTEP_RESET_FRAME_WAIT_S`: the new episode begins on the stream's first frame sent after the reset.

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
from dataclasses import dataclass

import numpy as np

from omniclone.collect.command_buffer import CommandBuffer
from omniclone.collect.layout import Command, frame_to_command
from omniclone.controller.base import Controller
from omniclone.embodiment.state import RobotState
from omniclone.embodiment.timing import POLICY_DT
from omniclone.motion.frame import ReferenceFrame
from omniclone.runtime.backend import RobotBackend
from omniclone.runtime.loop import ControllerErrorPolicy, ControllerFault, LoopKernel, TickRecord
from omniclone.runtime.reference import pose_frame
from omniclone.runtime.rate import CallerPaced, SlewedClock, Tick, raise_thread_priority
from omniclone.runtime.report import LoopStats
from omniclone.runtime.safety import TargetLimits

logger = logging.getLogger(__name__)

DEFAULT_MAX_SLEW: float = 0.01  # hardware: at most 1 % longer ticks while a caller catches up
LOCKSTEP_AHEAD: int = 3  # lock-step: ticks the loop may run ahead of the caller (covers one 30 Hz camera period)
LOCKSTEP_FRAME_WAIT_S: float = 0.25  # lock-step, following a stream: longest a tick waits for the stream's next frame
LOCKSTEP_RESET_FRAME_WAIT_S: float = 5.0  # the same for the first tick after an episode reset (the stream starts the episode)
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


class CommandReference:
    """The kernel's reference provider for `omniclone_g1`: the command buffer's command at each tick's robot time."""

    def __init__(self, loop: ControlLoop) -> None:
        self.loop = loop
        self._command: Command | None = None
        self._restart = True  # the first tick resets the controller on its own window

    @property
    def mode(self) -> str:
        return self.loop.commands.mode

    def begin(self, state: RobotState, hands: np.ndarray, horizon: int) -> list[ReferenceFrame]:
        """The warm-up window: the robot's own pose, at rest."""
        return [pose_frame(state, state.time)] * (horizon + 1)

    def reference(self, tick: Tick, state: RobotState, hands: np.ndarray, horizon: int) -> list[ReferenceFrame]:
        self.loop.last_tick_time = state.time
        self._command, reference = self.loop.commands.reference_at(state.time, self.loop.period, state)
        return [reference] * (horizon + 1)

    def restart_controller(self) -> bool:
        restart, self._restart = self._restart, False
        return restart

    def wait_for_frame(self, timeout_s: float) -> bool:
        """Lock-step: commands come with the caller's samples, so a tick never waits for them."""
        return True

    def request_restart(self) -> None:
        self._restart = True

    def finish(self, record: TickRecord) -> None:
        loop = self.loop
        if record.error is not None:
            if loop.kernel.errors.consecutive == 1:
                logger.error("omniclone_g1: control tick %d failed: %s", record.tick.index, record.error)
            return
        loop.last_command = self._command
        loop.latest_state = record.state
        loop.samples.push(TickSample(record.tick.index, record.state.time, record.state, record.hands, self._command, loop.commands.mode))


class FollowedReference:
    """Another provider (a live teleop stream, `teleop.udp_frame_source.follow`) in the place of the command buffer; samples carry its reference as the command."""

    def __init__(self, loop: ControlLoop, inner) -> None:
        self.loop = loop
        self.inner = inner
        self._restart = False

    @property
    def mode(self) -> str:
        return "track" if self.inner.mode == "tracking" else "hold"

    def begin(self, state: RobotState, hands: np.ndarray, horizon: int) -> list[ReferenceFrame]:
        return self.inner.begin(state, hands, horizon)

    def reference(self, tick: Tick, state: RobotState, hands: np.ndarray, horizon: int) -> list[ReferenceFrame]:
        self.loop.last_tick_time = state.time
        return self.inner.reference(tick, state, hands, horizon)

    def restart_controller(self) -> bool:
        restart, self._restart = self._restart, False
        return self.inner.restart_controller() or restart

    def wait_for_frame(self, timeout_s: float) -> bool:
        """Lock-step: wait for the stream's next frame where the provider streams (`StreamReference`); a clip is always ready."""
        wait = getattr(self.inner, "wait_for_frame", None)
        return True if wait is None else wait(timeout_s)

    def request_restart(self) -> None:
        self._restart = True
        if hasattr(self.inner, "request_restart"):  # a clip is placed anew at the reset robot; a stream drops what was queued
            self.inner.request_restart()

    def finish(self, record: TickRecord) -> None:
        self.inner.finish(record)
        if record.error is None:
            command = frame_to_command(record.window[0])
            self.loop.last_command = command
            self.loop.latest_state = record.state
            self.loop.samples.push(TickSample(record.tick.index, record.state.time, record.state, record.hands, command, self.mode))


class ControlLoop:
    """Runs `controller` on `backend` at 50 Hz in a background thread (see the module docstring), on the runtime's loop kernel."""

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
        follow=None,
    ) -> None:
        """`follow`: a reference provider to track instead of `commands` (a live teleop stream in this process)."""
        self.backend = backend
        self.controller = controller
        self.commands = commands
        self.limits = limits
        self.samples = samples
        self.period = period
        self.lockstep = lockstep
        self.realtime = realtime and not lockstep  # lock-step runs on the caller's pace, never the wall clock
        self.stats = LoopStats(history=history)
        self.reference = CommandReference(self) if follow is None else FollowedReference(self, follow)
        self.kernel = LoopKernel(backend, controller, self.reference, limits, errors=ControllerErrorPolicy(fault_after=MAX_CONSECUTIVE_ERRORS),
                                 observers=[self.stats])
        self._stop = threading.Event()
        self._ticking = threading.Event()  # set once the warm-up is done and the timed ticks begin
        self._thread: threading.Thread | None = None
        self.fault: BaseException | None = None
        self.clock: SlewedClock | CallerPaced | None = None
        self.max_slew = float(getattr(backend, "max_clock_slew", DEFAULT_MAX_SLEW))
        self.priority = priority
        self.priority_set = False
        self.last_tick_time: float | None = None  # robot clock of the latest tick
        self.last_command: Command | None = None  # the command the latest tick tracked
        self._reset_request: Callable[[RobotState, Command | None], ReferenceFrame | None] | None = None
        self._reset_done = threading.Event()
        self._reset_layout = None
        self._after_reset = False  # lock-step: the next tick is the first of a new episode
        self.resets = 0
        self.latest_state: RobotState | None = None  # the robot's state at the latest completed tick (read by other threads)

    @property
    def slewed_ticks(self) -> int:
        return getattr(self.clock, "slewed_ticks", 0)

    def request_reset(self, make_frame: Callable[[RobotState, Command | None], ReferenceFrame | None], timeout: float = 10.0,
                      layout=None) -> bool:
        """Between two ticks, reset the back-end to `make_frame(state, latest command)` (see the module docstring), and a
        task scene to `layout` (`embodiment.task_layout.TaskLayout`; None: as it was).

        Returns once done (False if the loop did not get to it within `timeout`)."""
        if not self.running:
            return False
        self._reset_done.clear()
        self._reset_layout = layout
        self._reset_request = make_frame
        self.samples.wake()
        return self._reset_done.wait(timeout)

    def _between_ticks(self) -> None:
        if self._reset_request is None:
            return
        make_frame, self._reset_request = self._reset_request, None
        try:
            latest, _ = self.commands.latest()
            frame = make_frame(self.backend.read_state(), latest)
            if self._reset_layout is None:
                self.backend.reset_pose(frame)
            else:
                self.backend.reset_pose(frame, layout=self._reset_layout)
            self.samples.clear()
            self.reference.request_restart()
            self._after_reset = True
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

    def _slew(self) -> float:
        """How much longer the next tick is: in proportion to the complete samples a catching-up caller has not taken."""
        if not self.samples.consumer_active():
            return 0.0
        extra = self.samples.complete_backlog(self._camera_time()) - 2  # one camera frame completes up to 2 ticks at once
        return self.max_slew * min(1.0, max(0, extra) / 8)

    def _room(self) -> bool:
        if not self.samples.wait_for_room(LOCKSTEP_AHEAD, lambda: self._stop.is_set() or self._reset_request is not None):
            return False
        # After a reset the caller may still be starting the episode's stream: its first tick waits longer, so the
        # episode begins on the stream's first frame rather than on the last one sent before the reset.
        patience = LOCKSTEP_RESET_FRAME_WAIT_S if self._after_reset else LOCKSTEP_FRAME_WAIT_S
        self._after_reset = False
        deadline = time.monotonic() + patience
        while not self.reference.wait_for_frame(min(LOCKSTEP_FRAME_WAIT_S, max(deadline - time.monotonic(), 0.0))):
            if self._stop.is_set() or self._reset_request is not None or time.monotonic() >= deadline:
                break
        return True

    def _run(self) -> None:
        self.priority_set = raise_thread_priority(self.priority, "control")
        try:
            # in this thread: what the controller builds per thread (its FK's MjData) is built here; an untimed first
            # act, since a policy's first run (~100 ms) as the first tick would be a deadline miss
            self.kernel.prime(warm_up=True)
        except Exception as exc:  # noqa: BLE001 - the first real tick reports the same failure
            logger.warning("omniclone_g1: controller warm-up failed: %r", exc)
        rate_hz = 1.0 / self.period
        self.clock = self.kernel.pacer = (CallerPaced(rate_hz, self._room) if self.lockstep
                                          else SlewedClock(rate_hz, slew=self._slew, sleep=self.realtime))
        self._ticking.set()
        try:
            self.kernel.run(stop=self._stop, between=self._between_ticks)
        except Exception as exc:  # repeated controller errors (ControllerFault) or a back-end that failed
            self.fault = exc.__cause__ if isinstance(exc, ControllerFault) and exc.__cause__ is not None else exc
            logger.error("omniclone_g1: the control loop stopped: %r", exc)
            self.samples.close()
