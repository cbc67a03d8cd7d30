"""The policy server: receive the reference stream, run a controller at a fixed rate, drive the robot.

The loop is the runtime's kernel (`runtime.loop`) at 50 Hz on absolute deadlines; this module is
its reference provider (`TeleopReference`): release a frame from the FIFO (or hold the last) and
let the supervisor apply the stale timeout and ramps. The kernel runs the controller, applies the
target limits (joint range, torque, head, hands) and hands the PD targets to the robot back-end
(`sim` or `unitree`). A receiver thread fills the FIFO. The loop logs every tick (JSONL) and prints
a live summary once a second; nothing a packet does can stop it.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TextIO

import numpy as np

from omniclone.controller.base import Controller
from omniclone.embodiment.actuation import actuation_of
from omniclone.embodiment.frame_kinematics import FrameKinematics
from omniclone.embodiment.timing import POLICY_HZ
from omniclone.runtime.backend import RobotBackend
from omniclone.runtime.clock import monotonic_ns
from omniclone.runtime.loop import LoopKernel, TickRecord
from omniclone.runtime.rate import DEFAULT_SPIN_S, FixedRateClock, frozen_heap, loop_thread
from omniclone.runtime.report import StatusLog
from omniclone.runtime.safety import TargetLimits
from omniclone.teleop.address import format_endpoint
from omniclone.runtime.frame_buffer import DEFAULT_DEPTH, BufferTick, FrameBuffer
from omniclone.teleop.latency import LatencyStats
from omniclone.teleop.phase import PhaseLock, PhaseLockConfig
from omniclone.teleop.receiver import Receiver, ReceiverConfig
from omniclone.teleop.stream_reference import StreamReference
from omniclone.runtime.supervisor import ReferenceSupervisor, SupervisorConfig
from omniclone.viz.live_view import LiveView


@dataclass
class ServerConfig:
    receiver: ReceiverConfig = field(default_factory=ReceiverConfig)
    supervisor: SupervisorConfig = field(default_factory=SupervisorConfig)
    buffer_frames: int = DEFAULT_DEPTH  # f: frames of deliberate delay in the FIFO
    rate_hz: float = POLICY_HZ
    spin_s: float = DEFAULT_SPIN_S  # busy-wait this long before each deadline instead of sleeping
    realtime: bool = False  # SCHED_FIFO for the loop thread (and, one level below, the receiving thread), where permitted
    realtime_priority: int = 50
    switch_interval_s: float | None = 0.0005  # CPython GIL hand-over interval while serving (default 5 ms)
    log_path: Path | None = None  # JSONL: start, every tick, mode changes, summaries, end
    summary_every_s: float = 1.0
    keep_history: bool = False  # keep a ServedTick per tick in memory (tests, analysis)
    phase_lock: PhaseLockConfig = field(default_factory=PhaseLockConfig)  # align ticks to the stream's due instants


@dataclass
class ServedTick:
    """One tick of `teleop serve` as the tests and analyses read it (`ServerConfig.keep_history`)."""

    index: int
    deadline_ns: int
    woke_ns: int
    mode: str
    sequence: int | None  # the frame tracked (fresh or held)
    fresh: bool
    ramping: bool
    joint_targets: np.ndarray  # written to the robot (after the target limits)
    depth: int
    controller_targets: np.ndarray | None = None  # the controller's joint targets before the limits (None: it failed)


class TeleopReference(StreamReference):
    """`StreamReference` with the phase lock and the server's latency statistics, history, log and status line."""

    def __init__(self, server: TeleopServer) -> None:
        super().__init__(server.buffer, server.receiver, server.config.supervisor, server.kinematics)
        self.server = server
        self._previous_woke: int | None = None
        self._changes = 0

    def released(self, now_ns: int, btick: BufferTick) -> None:
        srv, current = self.server, btick.current
        if btick.fresh and not btick.skipped and current is not None and current.stamps.buffered <= current.due_ns:
            srv.clock.shift(srv.phase.shift_for(now_ns - current.due_ns, current.session))  # on-time frames only: late ones carry the link's jitter

    def on_frame(self, stamps) -> dict[str, int]:
        return self.server.stats.add_frame(stamps)

    def finish(self, record: TickRecord) -> None:
        super().finish(record)
        srv, cfg, btick, tick = self.server, self.server.config, self.btick, record.tick
        supervisor = self.supervisor
        tracked = btick.current if btick is not None else None
        fresh = btick is not None and btick.fresh
        now = tick.woke_ns
        srv.stats.add_tick(tick.lateness_ns, None if self._previous_woke is None else now - self._previous_woke)
        self._previous_woke = now
        seqno = tracked.sequence if tracked is not None else None
        depth = btick.depth if btick is not None else 0
        if cfg.keep_history:
            srv.history.append(ServedTick(tick.index, tick.deadline_ns, now, supervisor.mode, seqno, fresh, supervisor.ramping, record.targets.joints.copy(), depth,
                                          None if record.action is None else np.array(record.action.joint_targets, float)))
        out = srv.out
        if srv.view is not None and record.window is not None:
            srv.view.log_tick(tick.index, record.state, record.window[0],
                              None if self.stages is None else {k: v / 1e6 for k, v in self.stages.items()}, mode=supervisor.mode)
        if out.logging:
            rec = {"type": "tick", "k": tick.index, "late_us": round(tick.lateness_ns / 1e3, 1), "mode": supervisor.mode, "seq": seqno, "fresh": fresh, "depth": depth}
            if tick.missed:
                rec["missed"] = tick.missed
            if self.stages is not None:
                rec["us"] = {k: round(v / 1e3, 1) for k, v in self.stages.items()}
            rec["loop_us"] = {k: round(v / 1e3, 1) for k, v in record.stages_ns.items()}  # the kernel's own stages of this tick
            out.write(rec)
        while self._changes < len(supervisor.changes):
            ch = supervisor.changes[self._changes]
            self._changes += 1
            t_s = (ch.time_ns - srv._started_ns) / 1e9
            out.write({"type": "mode", "t_s": t_s, "from": ch.old, "to": ch.new, "why": ch.why})
            out.say(f"[{t_s:7.2f} s] {ch.old} -> {ch.new}: {ch.why}", newline=True)
        if (tick.index + 1) % srv.summary_every == 0:
            line = srv.summary_line(srv.summary_every)
            out.status(line, {"t_s": (monotonic_ns() - srv._started_ns) / 1e9})


class TeleopServer:
    """Receiver + FIFO + supervisor (`TeleopReference`) on the loop kernel with a controller and a robot back-end."""

    def __init__(
        self,
        config: ServerConfig,
        controller: Controller,
        robot: RobotBackend,
        *,
        kinematics: FrameKinematics | None = None,
        limits: TargetLimits | None = None,
        summary_stream: TextIO | None = sys.stderr,
        view: LiveView | None = None,
    ) -> None:
        """`limits`: the target limits (default: those of the controller's actuation model)."""
        self.config = config
        self.view = view  # per-tick hook: the live view (`omniclone.viz`), opened and closed by the caller
        self.controller = controller
        self.robot = robot
        self.kinematics = kinematics if kinematics is not None else FrameKinematics()  # the loop thread's own
        self.buffer = FrameBuffer(config.buffer_frames, 1.0 / config.rate_hz)
        receiver_config = config.receiver
        if config.realtime and receiver_config.realtime_priority is None:
            receiver_config = replace(receiver_config, realtime_priority=config.realtime_priority - 1)
        self.receiver = Receiver(receiver_config, self.buffer)  # builds its own FrameKinematics for its thread
        self.stats = LatencyStats()
        self.history: list[ServedTick] = []
        self.clock: FixedRateClock | None = None
        self.phase: PhaseLock | None = None
        self.priority = "normal priority"
        limits = limits if limits is not None else TargetLimits(actuation=actuation_of(controller))
        self.reference = TeleopReference(self)
        self.kernel = LoopKernel(robot, controller, self.reference, limits)
        self.out = StatusLog(config.log_path, summary_stream)
        self.summary_every = max(1, int(round(config.summary_every_s * config.rate_hz)))
        self._started_ns = 0

    @property
    def supervisor(self) -> ReferenceSupervisor | None:
        return self.reference.supervisor

    @property
    def controller_errors(self) -> int:
        return self.kernel.errors.errors

    @property
    def last_controller_error(self) -> str:
        return self.kernel.errors.last_error

    @property
    def address(self) -> tuple[str, int]:
        return self.receiver.address

    def open(self) -> tuple[str, int]:
        """Bind the receiving socket (before `run`, so a sender can be pointed at the real port)."""
        return self.receiver.open()

    def run(self, duration_s: float | None = None, stop=None) -> dict:
        """Serve until `duration_s` has passed or `stop` (a threading.Event) is set; returns the final report."""
        cfg = self.config
        if self.receiver._sock is None:
            self.open()
        self.receiver.start()
        try:
            with loop_thread(cfg.realtime_priority if cfg.realtime else 0, cfg.switch_interval_s, "teleop") as priority:
                self.priority = priority
                self.out.open(self._start_record())
                self.kernel.prime()
                with frozen_heap():
                    clock = self.clock = self.kernel.pacer = FixedRateClock(cfg.rate_hz, spin_s=cfg.spin_s)
                    self.phase = PhaseLock(clock.period_ns, cfg.phase_lock)
                    self._started_ns = clock.start_ns
                    self.kernel.run(duration_s, stop)
        finally:
            self.receiver.stop()
            report = self.report()
            self.out.close(report, self.summary_line(None))
        return report

    # -- reporting ---------------------------------------------------------------------------------------

    def report(self) -> dict:
        """Counters of every part and the latency / timing figures so far."""
        clock = self.clock
        return {
            "listen": format_endpoint(self.receiver.address),
            "authentication": "required" if self.receiver.require_auth else "off",
            "buffer_frames": self.config.buffer_frames,
            "buffer_delay_ms": self.buffer.delay_ns / 1e6,
            "rate_hz": self.config.rate_hz,
            "priority": self.priority,
            "receiver_priority": self.receiver.priority,
            "ticks": clock.index if clock else 0,
            "overruns": clock.overruns if clock else 0,
            "phase_lock": {"enabled": self.config.phase_lock.enabled, "updates": self.phase.updates if self.phase else 0,
                           "acquisitions": self.phase.acquisitions if self.phase else 0,
                           "total_shift_ms": round(self.phase.total_shift_ns / 1e6, 3) if self.phase else 0.0},
            "missed_deadlines": clock.missed if clock else 0,
            "controller": type(self.controller).__name__,
            "controller_errors": self.controller_errors,
            "last_controller_error": self.last_controller_error,
            "mode": self.supervisor.mode if self.supervisor else "waiting",
            "mode_changes": [asdict(c) for c in (self.supervisor.changes if self.supervisor else [])],
            "receiver": self.receiver.counters.as_dict(),
            "last_rejection": self.receiver.last_error,
            "buffer": asdict(self.buffer.counters),
            "latency_exact_clock": self.stats.exact_clock,
            "latency": {k: (None if isinstance(v, float) and v != v else v) for k, v in self.stats.summary(nominal_period_ns=self.buffer.period_ns).items()},
            "robot": self.robot.stats(),  # the back-end's counters (a unitree robot's damping reason, ...)
        }

    def summary_line(self, last: int | None) -> str:
        c = self.receiver.counters
        b = self.buffer.counters
        s = self.stats.summary(last, self.buffer.period_ns)
        seqs = c.sequence
        t = (monotonic_ns() - self._started_ns) / 1e9 if self._started_ns else 0.0
        mode = self.supervisor.mode if self.supervisor else "waiting"
        approx = "" if self.stats.exact_clock else "~"
        return (
            f"teleop {t:6.1f}s {mode:9s} | rx {c.datagrams} ok {c.accepted} dup {seqs.get('duplicate', 0)} "
            f"ooo {seqs.get('out_of_order', 0) + seqs.get('old_session', 0)} bad {sum(c.wire.values())} addr {c.address} "
            f"refused {seqs.get('jump', 0) + seqs.get('busy', 0) + seqs.get('timestamp', 0)} | "
            f"fifo {len(self.buffer)} hold {b.held} skip {b.skipped} | e2e {approx}{s['end_to_end_p50_ms']:.1f}/{s['end_to_end_p99_ms']:.1f} ms "
            f"overhead {s['overhead_p50_ms']:.2f}/{s['overhead_p99_ms']:.2f} ms | late p99 {s['lateness_p99_ms']:.2f} ms "
            f"overruns {self.clock.overruns if self.clock else 0}"
        )

    def _start_record(self) -> dict:
        cfg = self.config
        return {
            "listen": format_endpoint(self.receiver.address),
            "buffer_frames": cfg.buffer_frames,
            "rate_hz": cfg.rate_hz,
            "stale_timeout_s": cfg.supervisor.stale_timeout_s,
            "safe_hold": cfg.supervisor.safe_hold,
            "ramp_s": cfg.supervisor.ramp_s,
            "controller": type(self.controller).__name__,
            "authentication": "required" if self.receiver.require_auth else "off",
        }
