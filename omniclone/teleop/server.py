"""The policy server: receive the reference stream, run a controller at a fixed rate, drive the robot.

One loop thread at 50 Hz (absolute deadlines): release a frame from the FIFO (or hold the last),
let the supervisor apply the stale timeout and ramps, run the controller, clamp to the joint
limits and hand the PD targets to the robot. A receiver thread fills the FIFO. The loop logs
every tick (JSONL) and prints a live summary once a second; nothing a packet does can stop it.
"""

from __future__ import annotations

import gc
import json
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TextIO

import numpy as np

from omniclone.controller.base import Controller
from omniclone.embodiment.g1 import joint_limits
from omniclone.embodiment.timing import POLICY_HZ
from omniclone.teleop.address import format_endpoint
from omniclone.teleop.buffer import DEFAULT_DEPTH, BufferTick, FrameBuffer
from omniclone.teleop.clock import monotonic_ns
from omniclone.teleop.latency import LatencyStats
from omniclone.teleop.rate import DEFAULT_SPIN_S, FixedRateClock, current_scheduling, restore_scheduling, set_realtime_priority, set_timer_slack
from omniclone.teleop.receiver import Receiver, ReceiverConfig
from omniclone.teleop.phase import PhaseLock, PhaseLockConfig
from omniclone.embodiment.frame_kinematics import FrameKinematics
from omniclone.teleop.robot import TeleopRobot
from omniclone.teleop.supervisor import TRACKING, ReferenceSupervisor, SupervisorConfig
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
    keep_history: bool = False  # keep a TickRecord per tick in memory (tests, analysis)
    phase_lock: PhaseLockConfig = field(default_factory=PhaseLockConfig)  # align ticks to the stream's due instants


@dataclass
class TickRecord:
    index: int
    deadline_ns: int
    woke_ns: int
    mode: str
    sequence: int | None  # the frame tracked (fresh or held)
    fresh: bool
    ramping: bool
    joint_targets: np.ndarray
    depth: int


class TeleopServer:
    """Receiver + FIFO + supervisor + controller + robot, at a fixed rate."""

    def __init__(
        self,
        config: ServerConfig,
        controller: Controller,
        robot: TeleopRobot,
        *,
        kinematics: FrameKinematics | None = None,
        summary_stream: TextIO | None = sys.stderr,
        view: LiveView | None = None,
    ) -> None:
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
        self.summary_stream = summary_stream
        self.stats = LatencyStats()
        self.history: list[TickRecord] = []
        self.supervisor: ReferenceSupervisor | None = None
        self.clock: FixedRateClock | None = None
        self.phase: PhaseLock | None = None
        self.controller_errors = 0
        self.last_controller_error = ""
        self.priority = "normal priority"
        self._limits = joint_limits()
        self._log: TextIO | None = None
        self._started_ns = 0

    @property
    def address(self) -> tuple[str, int]:
        return self.receiver.address

    def open(self) -> tuple[str, int]:
        """Bind the receiving socket (before `run`, so a sender can be pointed at the real port)."""
        return self.receiver.open()

    # -- the loop --------------------------------------------------------------------------------------

    def run(self, duration_s: float | None = None, stop=None) -> dict:
        """Serve until `duration_s` has passed or `stop` (a threading.Event) is set; returns the final report."""
        cfg = self.config
        if self.receiver._sock is None:
            self.open()
        self.receiver.start()
        saved_scheduling = current_scheduling()
        if cfg.realtime:
            self.priority = set_realtime_priority(cfg.realtime_priority)
        set_timer_slack(1)
        old_interval = sys.getswitchinterval()
        if cfg.switch_interval_s:
            sys.setswitchinterval(cfg.switch_interval_s)
        self._open_log()
        horizon = int(getattr(self.controller, "horizon", 0))
        state = self.robot.state()
        supervisor = self.supervisor = ReferenceSupervisor(cfg.supervisor, state, self.kinematics)
        window = supervisor.step(monotonic_ns(), BufferTick(None, False, 0, [], 0), None, state, horizon)
        self.controller.reset(state, window)
        targets = self._limits.clamp(window[0].joint_pos)
        gc.collect()
        gc.freeze()  # everything built so far is permanent: keep the collector's pauses short
        clock = self.clock = FixedRateClock(cfg.rate_hz, spin_s=cfg.spin_s)
        phase = self.phase = PhaseLock(clock.period_ns, cfg.phase_lock)
        self._started_ns = clock.start_ns
        end_ns = clock.start_ns + int(duration_s * 1e9) if duration_s is not None else None
        summary_every = max(1, int(round(cfg.summary_every_s * cfg.rate_hz)))
        n_changes = 0
        previous_woke: int | None = None
        try:
            while not (stop is not None and stop.is_set()):
                tick = clock.wait()
                if end_ns is not None and tick.deadline_ns >= end_ns:
                    break
                now = tick.woke_ns
                btick = self.buffer.tick(now, horizon)
                current = btick.current
                if btick.fresh and not btick.skipped and current is not None and current.stamps.buffered <= current.due_ns:
                    clock.shift(phase.shift_for(now - current.due_ns, current.session))  # on-time frames only: late ones carry the link's jitter
                head = None
                try:
                    window = supervisor.step(now, btick, self.receiver.last_accepted_ns, state, horizon)
                    action = self.controller.act(state, window)
                    targets = self._limits.clamp(action.joint_targets)
                    head = action.head_targets
                except Exception as exc:  # noqa: BLE001 - a controller failure holds the last targets, never stops the loop
                    self.controller_errors += 1
                    self.last_controller_error = repr(exc)
                t_policy = monotonic_ns()
                t_pd = monotonic_ns()
                self.robot.command(targets, head)
                tracked = btick.current
                stages = None
                if btick.fresh and supervisor.mode == TRACKING and tracked is not None:
                    tracked.stamps.policy = t_policy
                    tracked.stamps.pd_target = t_pd
                    stages = self.stats.add_frame(tracked.stamps)
                state = self.robot.state()
                if self.view is not None:
                    self.view.log_tick(tick.index, state, window[0], None if stages is None else {k: v / 1e6 for k, v in stages.items()}, mode=supervisor.mode)
                self.stats.add_tick(tick.lateness_ns, None if previous_woke is None else now - previous_woke)
                previous_woke = now
                seqno = tracked.sequence if tracked is not None else None
                if cfg.keep_history:
                    self.history.append(TickRecord(tick.index, tick.deadline_ns, now, supervisor.mode, seqno, btick.fresh, supervisor.ramping, targets.copy(), btick.depth))
                if self._log is not None:
                    rec = {"type": "tick", "k": tick.index, "late_us": round(tick.lateness_ns / 1e3, 1), "mode": supervisor.mode, "seq": seqno, "fresh": btick.fresh, "depth": btick.depth}
                    if tick.missed:
                        rec["missed"] = tick.missed
                    if stages is not None:
                        rec["us"] = {k: round(v / 1e3, 1) for k, v in stages.items()}
                    self._log.write(json.dumps(rec) + "\n")
                while n_changes < len(supervisor.changes):
                    ch = supervisor.changes[n_changes]
                    n_changes += 1
                    self._write({"type": "mode", "t_s": (ch.time_ns - self._started_ns) / 1e9, "from": ch.old, "to": ch.new, "why": ch.why})
                    self._say(f"[{(ch.time_ns - self._started_ns) / 1e9:7.2f} s] {ch.old} -> {ch.new}: {ch.why}", newline=True)
                if (tick.index + 1) % summary_every == 0:
                    self._summary(summary_every)
        finally:
            sys.setswitchinterval(old_interval)
            restore_scheduling(saved_scheduling)
            gc.unfreeze()
            self.receiver.stop()
            report = self.report()
            self._write({"type": "end", **report})
            self._say(self.summary_line(None), newline=True)
            if self._log is not None:
                self._log.close()
                self._log = None
                if cfg.log_path is not None:
                    Path(cfg.log_path).with_suffix(".summary.json").write_text(json.dumps(report, indent=2))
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

    def _summary(self, last: int) -> None:
        line = self.summary_line(last)
        self._say(line)
        self._write({"type": "summary", "t_s": (monotonic_ns() - self._started_ns) / 1e9, "line": line})
        if self._log is not None:
            self._log.flush()

    def _say(self, line: str, newline: bool = False) -> None:
        out = self.summary_stream
        if out is None:
            return
        if getattr(out, "isatty", lambda: False)() and not newline:
            out.write("\r" + line + "\033[K")
        else:
            out.write(("\r\033[K" if getattr(out, "isatty", lambda: False)() else "") + line + "\n")
        out.flush()

    def _open_log(self) -> None:
        path = self.config.log_path
        if path is None:
            return
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self._log = path.open("w", buffering=1 << 16)
        cfg = self.config
        self._write(
            {
                "type": "start",
                "wall_time": time.time(),
                "listen": format_endpoint(self.receiver.address),
                "buffer_frames": cfg.buffer_frames,
                "rate_hz": cfg.rate_hz,
                "stale_timeout_s": cfg.supervisor.stale_timeout_s,
                "safe_hold": cfg.supervisor.safe_hold,
                "ramp_s": cfg.supervisor.ramp_s,
                "controller": type(self.controller).__name__,
                "authentication": "required" if self.receiver.require_auth else "off",
            }
        )

    def _write(self, record: dict) -> None:
        if self._log is not None:
            self._log.write(json.dumps(record, default=_jsonable) + "\n")


def _jsonable(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return str(x)
