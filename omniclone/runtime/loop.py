"""The one 50 Hz loop kernel of every robot path: read the robot, ask a reference provider, run the controller, limit, write.

`LoopKernel.tick` is one control period, in this order, each step stamped on the monotonic clock:

  read       `backend.read_state()`, `backend.read_hands()`
  reference  `provider.reference(...)`: the reference window (1 + controller.horizon frames)
  policy     `controller.act(state, window)`
  limits     `TargetLimits.apply`: joint range, torque, head and hand ranges (every path alike)
  write      `backend.write_targets(targets)` (the simulator steps its physics here)

so each stage in `TickRecord.stages_ns` times exactly what its name says. A failure of the
reference, the controller or the limits holds the last targets (`ControllerErrorPolicy` decides
when that becomes a fault). The reference provider is what makes a command: the reference supervisor (`runtime.supervisor`),
the command buffer of `omniclone_g1`, the VLA chunk executor. A `Pacer` says when a tick is due
(`rate.FixedRateClock`, `rate.SlewedClock`, or a caller-paced one). Observers get every tick's
`TickRecord` (robot state, reference window, targets, mode, latency stages) after the write.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from omniclone.controller.base import Controller, TrackerAction
from omniclone.embodiment import head as H
from omniclone.embodiment.state import RobotState
from omniclone.motion.frame import ReferenceFrame
from omniclone.runtime.backend import RobotBackend
from omniclone.runtime.clock import monotonic_ns
from omniclone.runtime.rate import Tick
from omniclone.runtime.safety import LimitReport, TargetLimits, Targets

STAGES: tuple[str, ...] = ("read", "reference", "policy", "limits", "write")


class ReferenceProvider(Protocol):
    """What a command turns into each tick: the reference window the controller tracks."""

    @property
    def mode(self) -> str: ...

    def begin(self, state: RobotState, hands: np.ndarray, horizon: int) -> list[ReferenceFrame]:
        """The window before the first tick (the controller is reset on it)."""
        ...

    def reference(self, tick: Tick, state: RobotState, hands: np.ndarray, horizon: int) -> list[ReferenceFrame]:
        """The window (1 + horizon frames) to track at this tick."""
        ...

    def restart_controller(self) -> bool:
        """True when the controller must be reset on this tick's window (a new episode)."""
        ...

    def finish(self, record: TickRecord) -> None:
        """This tick's outcome, after the targets were written (latency stamps, samples, logs)."""
        ...


class Pacer(Protocol):
    period_ns: int
    realtime: bool  # ticks have deadlines (False: the caller paces the loop)

    def wait(self) -> Tick | None:
        """Block until the next tick is due and return it; None: no tick now (ask again)."""
        ...

    def tick_done(self, tick: Tick, done_ns: int) -> None:
        """The tick's work ended at `done_ns` (a clock may stretch its next period)."""
        ...


class ControllerFault(RuntimeError):
    """The controller failed on too many consecutive ticks (`ControllerErrorPolicy.fault_after`)."""


@dataclass
class ControllerErrorPolicy:
    """What a failing reference/controller/limit step does: hold the last targets, and fault after `fault_after` in a row (None: never)."""

    fault_after: int | None = None
    errors: int = 0
    consecutive: int = 0
    last_error: str = ""

    def succeeded(self) -> None:
        self.consecutive = 0

    def failed(self, exc: BaseException) -> bool:
        """Count `exc`; True if the loop must now stop with a fault."""
        self.errors += 1
        self.consecutive += 1
        self.last_error = repr(exc)
        return self.fault_after is not None and self.consecutive >= self.fault_after


@dataclass(frozen=True)
class TickRecord:
    """One control period as it happened (handed to the provider and every observer)."""

    tick: Tick
    state: RobotState  # read at the start of the tick
    hands: np.ndarray
    window: list[ReferenceFrame] | None  # None when the reference step failed
    action: TrackerAction | None  # the controller's output before the limits (None when a step failed)
    targets: Targets  # what was written (the last good targets after a failure)
    limited: LimitReport | None
    mode: str
    stages_ns: dict[str, int]  # STAGES, each the time its step took
    stamps_ns: dict[str, int]  # the monotonic instant each stage ended
    done_ns: int
    error: str | None = None
    period_ns: int | None = 20_000_000  # None: a caller-paced loop, which has no deadlines

    @property
    def work_ns(self) -> int:
        return self.done_ns - self.tick.woke_ns

    @property
    def deadline_missed(self) -> bool:
        """The work ended after the next tick was due."""
        return self.period_ns is not None and self.done_ns > self.tick.deadline_ns + self.period_ns


@dataclass
class LoopKernel:
    """One controller on one back-end, fed by one reference provider, at the pacer's rate."""

    backend: RobotBackend
    controller: Controller
    provider: ReferenceProvider
    limits: TargetLimits
    pacer: Pacer | None = None
    errors: ControllerErrorPolicy = field(default_factory=ControllerErrorPolicy)
    observers: list[Callable[[TickRecord], None]] = field(default_factory=list)
    targets: Targets | None = None  # the last targets written
    ticks: int = 0

    @property
    def horizon(self) -> int:
        return int(getattr(self.controller, "horizon", 0))

    def prime(self, *, warm_up: bool = False) -> RobotState:
        """Before the first tick: the provider's initial window, the controller reset on it, targets = where the robot stands.

        `warm_up` runs one untimed `act` too: a policy's first call (ONNX session, FK model) can take ~100 ms."""
        state = self.backend.read_state()
        hands = np.asarray(self.backend.read_hands(), float)
        head = state.head_pos if state.head_pos is not None else H.HEAD_DEFAULT
        self.targets = Targets(np.asarray(state.joint_pos, float).copy(), np.asarray(head, float).copy(), hands.copy())
        window = self.provider.begin(state, hands, self.horizon)
        self.controller.reset(state, window)
        if warm_up:
            self.controller.act(state, window)
        return state

    def run(self, duration_s: float | None = None, stop: threading.Event | None = None, *,
            between: Callable[[], None] | None = None) -> None:
        """Tick until `duration_s` of deadlines have passed or `stop` is set (raises `ControllerFault`).

        `between` runs before every wait for a tick: work that must fall between two ticks (an episode reset)."""
        pacer = self.pacer
        end_ns: int | None = None
        while not (stop is not None and stop.is_set()):
            if between is not None:
                between()
            tick = pacer.wait()
            if tick is None:
                continue
            if duration_s is not None:
                if end_ns is None:
                    end_ns = getattr(pacer, "start_ns", tick.deadline_ns) + int(duration_s * 1e9)
                if tick.deadline_ns >= end_ns:
                    break
            record = self.tick(tick)
            pacer.tick_done(tick, record.done_ns)

    def tick(self, tick: Tick) -> TickRecord:
        """One control period (see the module docstring); raises `ControllerFault` when the error policy says so."""
        backend, provider = self.backend, self.provider
        t0 = tick.woke_ns
        state = backend.read_state()
        hands = np.asarray(backend.read_hands(), float)
        t_read = monotonic_ns()
        window = action = None
        limited = None
        error = None
        targets = self.targets
        t_ref = t_policy = t_limits = t_read
        try:
            window = provider.reference(tick, state, hands, self.horizon)
            t_ref = monotonic_ns()
            if provider.restart_controller():
                self.controller.reset(state, window)
            action = self.controller.act(state, window)
            t_policy = monotonic_ns()
            ref = window[0]
            head = _first(action.head_targets, ref.head_pos, targets.head)
            hand = _first(action.hand_targets, ref.hand_pos, targets.hands)
            targets, limited = self.limits.apply(Targets(action.joint_targets, np.asarray(head, float), np.asarray(hand, float)), state.joint_pos, state.joint_vel)
            t_limits = monotonic_ns()
            self.errors.succeeded()
        except Exception as exc:  # noqa: BLE001 - a failing step holds the last targets; the policy decides on a fault
            error = repr(exc)
            t_ref = max(t_ref, t_read)
            t_policy = t_limits = monotonic_ns()
            if self.errors.failed(exc):
                raise ControllerFault(f"{self.errors.consecutive} consecutive controller errors, the last: {error}") from exc
        backend.write_targets(targets)
        t_write = monotonic_ns()
        self.targets = targets
        self.ticks += 1
        stamps = {"read": t_read, "reference": t_ref, "policy": t_policy, "limits": t_limits, "write": t_write}
        stages = {"read": t_read - t0, "reference": t_ref - t_read, "policy": t_policy - t_ref, "limits": t_limits - t_policy, "write": t_write - t_limits}
        record = TickRecord(tick, state, hands, window, action, targets, limited, provider.mode, stages, stamps, t_write, error,
                            period_ns=self.pacer.period_ns if self.pacer is not None and self.pacer.realtime else None)
        provider.finish(record)
        for observe in self.observers:
            observe(record)
        return record


def _first(*values):
    """The first of `values` that is not None."""
    return next(v for v in values if v is not None)
