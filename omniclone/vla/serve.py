"""The closed loop of `omniclone vla-serve`: camera + state + task -> chunk -> FK -> tracker -> robot, at 50 Hz.

One control thread with absolute deadlines (`teleop.rate.FixedRateClock`), under SCHED_FIFO where
the system permits: read the robot, record the observation, hand the inference thread a snapshot
when the executor asks for the next chunk, take in finished chunks, run the tracker on the
executor's reference window, clamp the targets (`collect.safety.TargetLimits`) and write them.
Nothing in a tick waits for inference; a failing controller holds the last targets. The loop
prints a status line once a second (chunk age, inference latency, executed steps) and writes a
JSONL log: a start record, every tick, every chunk, the summaries and the final report.
"""

from __future__ import annotations

import gc
import json
import logging
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from omniclone.embodiment.actuation import actuation_of
from omniclone.collect.backend import RobotBackend
from omniclone.collect.control_loop import raise_thread_priority
from omniclone.collect.layout import state_vector
from omniclone.collect.safety import TargetLimits, Targets
from omniclone.controller.base import Controller
from omniclone.embodiment import head as H
from omniclone.embodiment.timing import POLICY_HZ
from omniclone.teleop.rate import DEFAULT_SPIN_S, FixedRateClock, set_timer_slack
from omniclone.vla.action_space import ActionSpace
from omniclone.vla.executor import ChunkExecutor, ChunkRecord, ExecutorConfig
from omniclone.vla.fk_bridge import FKBridge
from omniclone.vla.inference import InferenceWorker
from omniclone.vla.policy import ChunkPolicy, ObservationHistory, PolicyError, history_depth
from omniclone.viz.live_view import LiveView

logger = logging.getLogger(__name__)


@dataclass
class ServeConfig:
    executor: ExecutorConfig = field(default_factory=ExecutorConfig)
    task: str = ""
    rate_hz: float = POLICY_HZ
    realtime_priority: int = 10  # SCHED_FIFO priority of the control thread where permitted (0: normal scheduling)
    switch_interval_s: float = 0.0005  # CPython GIL hand-over while serving (default 5 ms)
    spin_s: float = DEFAULT_SPIN_S
    camera_timeout_s: float = 10.0  # wait this long for the first head-camera frame
    log_path: Path | None = None
    log_ticks: bool = True
    status_every_s: float = 1.0


@dataclass
class TickTiming:
    work_ms: list[float] = field(default_factory=list)
    late_ms: list[float] = field(default_factory=list)
    deadline_misses: int = 0  # ticks whose work ended after the next tick was due
    controller_errors: int = 0
    last_controller_error: str = ""


def _percentiles(values: list[float], *qs: float) -> list[float | None]:
    if not values:
        return [None] * len(qs)
    arr = np.asarray(values)
    return [float(np.percentile(arr, q)) for q in qs]


class VLAServer:
    """Serves one `ChunkPolicy` on a connected robot back-end with a `Controller`."""

    def __init__(self, config: ServeConfig, policy: ChunkPolicy, backend: RobotBackend, controller: Controller, *,
                 controller_name: str = "", status_stream: TextIO | None = sys.stderr, bridge: FKBridge | None = None,
                 view: LiveView | None = None) -> None:
        cfg = config
        if policy.chunk_size < cfg.executor.chunk:
            raise PolicyError(f"{policy.description} predicts {policy.chunk_size} steps per chunk; --chunk {cfg.executor.chunk} needs at least that many")
        if policy.needs_image and backend.camera is None:
            raise PolicyError(f"{policy.description} needs the head camera, and this robot back-end has none")
        self.config = cfg
        self.policy = policy
        self.backend = backend
        self.controller = controller
        self.controller_name = controller_name or type(controller).__name__
        self.view = view  # per-tick hook: the live view (`omniclone.viz`), opened and closed by the caller
        self.status_stream = status_stream
        self.dt = 1.0 / cfg.rate_hz
        self.space = ActionSpace(policy.action_names)
        self.executor = ChunkExecutor(cfg.executor, self.space, int(getattr(controller, "horizon", 0)), bridge=bridge, dt=self.dt)
        self.history = ObservationHistory(history_depth(policy.observation_offsets))
        self.limits = TargetLimits(actuation=actuation_of(controller))
        self.worker = InferenceWorker(policy)
        self.timing = TickTiming()
        self.clock: FixedRateClock | None = None
        self.priority_set = False
        self.fault: BaseException | None = None
        self._log: TextIO | None = None
        self._bar = None  # tqdm status line
        self._seq = 0
        self._report: dict | None = None

    # -- running --------------------------------------------------------------------------------------

    def run(self, duration_s: float | None = None, stop: threading.Event | None = None) -> dict:
        """Serve until `duration_s` passes or `stop` is set (Ctrl-C sets it); returns the final report."""
        stop = stop if stop is not None else threading.Event()
        self._wait_for_camera()
        # Threads started by the control thread would inherit its real-time priority: start the others here.
        self.worker.start()
        self._open_status()
        thread = threading.Thread(target=self._loop_guarded, args=(duration_s, stop), name="omniclone-vla-control")
        thread.start()
        try:
            while thread.is_alive():
                thread.join(0.2)
        except KeyboardInterrupt:
            stop.set()
            thread.join()
        finally:
            self.worker.stop()
        if self.fault is not None:
            raise self.fault
        return self._report or self.report()

    def _wait_for_camera(self) -> None:
        cam = self.backend.camera
        if not self.policy.needs_image or cam is None:
            return
        deadline = time.monotonic() + self.config.camera_timeout_s
        while cam.latest() is None:
            if time.monotonic() > deadline:
                raise PolicyError(f"no head-camera frame within {self.config.camera_timeout_s:g} s ({self.backend.stats()})")
            time.sleep(0.01)

    def _loop_guarded(self, duration_s: float | None, stop: threading.Event) -> None:
        try:
            self._loop(duration_s, stop)
        except BaseException as exc:  # reported to the caller by run()
            self.fault = exc
            logger.exception("vla: the control loop stopped")

    def _loop(self, duration_s: float | None, stop: threading.Event) -> None:
        cfg = self.config
        backend, executor, controller = self.backend, self.executor, self.controller
        self.priority_set = raise_thread_priority(cfg.realtime_priority, "vla control")
        set_timer_slack(1)
        old_interval = sys.getswitchinterval()
        sys.setswitchinterval(cfg.switch_interval_s)
        self._open_log()
        state = backend.read_state()
        hands = backend.read_hands()
        executor.start(0, state, hands)
        window = executor.step(0, state)
        controller.reset(state, window)
        head = state.head_pos if state.head_pos is not None else H.HEAD_DEFAULT
        targets = Targets(np.asarray(state.joint_pos, float).copy(), np.asarray(head, float), np.asarray(hands, float))
        gc.collect()
        gc.freeze()  # what exists now is permanent: keep the collector's pauses short
        clock = self.clock = FixedRateClock(cfg.rate_hz, spin_s=cfg.spin_s)
        end_ns = clock.start_ns + int(duration_s * 1e9) if duration_s is not None else None
        period_ns = clock.period_ns
        status_every = max(1, int(round(cfg.status_every_s * cfg.rate_hz)))
        timing = self.timing
        try:
            while not stop.is_set():
                tick = clock.wait()
                if end_ns is not None and tick.deadline_ns >= end_ns:
                    break
                k = tick.index
                state = backend.read_state()
                hands = backend.read_hands()
                frame = backend.camera.latest() if backend.camera is not None else None
                head = state.head_pos if state.head_pos is not None else H.HEAD_DEFAULT
                self.history.push(k, state.time, state_vector(state.joint_pos, hands, state.imu_quat, head), None if frame is None else frame.image)
                for result in self.worker.poll():
                    executor.receive(result, k)
                window = executor.step(k, state)
                for event, record in executor.drain_events():
                    self._log_chunk(event, record, k)
                if executor.wants_request(k):
                    if self.worker.submit(self._seq, self.history.snapshot(self.policy.observation_offsets, cfg.task)):
                        executor.requested()
                        self._seq += 1
                try:
                    action = controller.act(state, window)
                    ref = window[0]
                    head_t = action.head_targets if action.head_targets is not None else ref.head_pos
                    hand_t = action.hand_targets if action.hand_targets is not None else ref.hand_pos
                    targets, _ = self.limits.apply(Targets(action.joint_targets, np.asarray(head_t, float), np.asarray(hand_t, float)), state.joint_pos)
                except Exception as exc:  # noqa: BLE001 - a controller failure holds the last targets
                    timing.controller_errors += 1
                    timing.last_controller_error = repr(exc)
                backend.write_targets(targets)
                done_ns = time.monotonic_ns()
                work_ms = (done_ns - tick.woke_ns) / 1e6
                timing.work_ms.append(work_ms)
                timing.late_ms.append(tick.lateness_ns / 1e6)
                missed = done_ns > tick.deadline_ns + period_ns
                timing.deadline_misses += missed
                if self.view is not None:
                    lat = executor.stats.latency_s
                    self.view.log_tick(k, state, window[0], {"tick_work": work_ms, "wake_late": tick.lateness_ns / 1e6,
                                                             "inference": lat[-1] * 1e3 if lat else None}, mode=executor.mode)
                if self._log is not None and cfg.log_ticks:
                    active = executor.active
                    rec = {"type": "tick", "k": k, "late_us": round(tick.lateness_ns / 1e3, 1), "work_us": round(work_ms * 1e3, 1),
                           "mode": executor.mode, "chunk": None if active is None else active.seq,
                           "step": None if active is None else k - active.obs_tick}
                    if missed or tick.missed:
                        rec["missed"] = int(missed) + tick.missed
                    self._log.write(json.dumps(rec) + "\n")
                if (k + 1) % status_every == 0:
                    self._status(k)
        finally:
            sys.setswitchinterval(old_interval)
            gc.unfreeze()
            self._report = self.report()
            self._write({"type": "end", **self._report})
            self._say(self.status_line(self.clock.index if self.clock else 0))
            if self._bar is not None:
                self._bar.close()
            if self._log is not None:
                self._log.close()
                self._log = None
                if cfg.log_path is not None:
                    Path(cfg.log_path).with_suffix(".summary.json").write_text(json.dumps(self._report, indent=2, default=str))

    # -- reporting -------------------------------------------------------------------------------------

    def report(self) -> dict:
        ex, st, timing, clock = self.executor, self.executor.stats, self.timing, self.clock
        executed = [r.executed for r in st.records if r.outcome == "executed"]
        ages = [r.first_step * self.dt * 1e3 for r in st.records if r.outcome == "executed"]
        lat = [1e3 * v for v in st.latency_s]
        work = _percentiles(timing.work_ms, 50, 99)
        late = _percentiles(timing.late_ms, 99)
        lat_p = _percentiles(lat, 50, 95)
        fk = _percentiles(st.fk_ms, 50, 99)
        age = _percentiles(ages, 50)
        return {
            "policy": self.policy.description,
            "action_columns": self.space.dim,
            "chunk": ex.config.chunk,
            "exec": ex.config.exec_steps,
            "blend": ex.config.blend,
            "controller": self.controller_name,
            "rate_hz": self.config.rate_hz,
            "realtime_priority": self.priority_set,
            "ticks": len(timing.work_ms),
            "deadline_misses": timing.deadline_misses,
            "skipped_deadlines": clock.missed if clock else 0,
            "tick_work_ms_p50": work[0],
            "tick_work_ms_p99": work[1],
            "tick_work_ms_max": max(timing.work_ms) if timing.work_ms else None,
            "wake_late_ms_p99": late[0],
            "requests": st.requests,
            "chunks_received": st.received,
            "chunks_executed": st.executed_chunks,
            "chunks_stale": st.stale,
            "chunks_invalid": st.invalid,
            "inference_errors": st.errors,
            "chunks_superseded": st.superseded,
            "executed_steps": st.executed_steps,
            "executed_steps_per_chunk": executed,
            "held_ticks": st.held_ticks,
            "safe_holds": st.safe_holds,
            "inference_latency_ms_p50": lat_p[0],
            "inference_latency_ms_p95": lat_p[1],
            "inference_latency_ms_max": max(lat) if lat else None,
            "chunk_age_at_switch_ms_p50": age[0],
            "fk_ms_p50": fk[0],
            "fk_ms_p99": fk[1],
            "controller_errors": timing.controller_errors,
            "last_controller_error": timing.last_controller_error,
            "last_chunk_problem": st.last_reason,
            "mode": ex.mode,
        }

    def status_line(self, k: int) -> str:
        ex, st = self.executor, self.executor.stats
        age = ex.chunk_age_ticks(k)
        active = ex.active
        age_txt = "-" if age is None else f"{age * self.dt * 1e3:4.0f} ms"
        last_lat = f"{st.latency_s[-1] * 1e3:5.0f} ms" if st.latency_s else "    -"
        exec_txt = "-" if active is None else f"{active.executed}/{ex.config.exec_steps}"
        t = k * self.dt
        return (
            f"vla {t:6.1f}s {ex.mode:9s} | chunk #{active.seq if active else '-'} age {age_txt} | infer {last_lat} | "
            f"exec {exec_txt} steps {st.executed_steps} held {st.held_ticks} | stale {st.stale} bad {st.invalid} err {st.errors} | "
            f"miss {self.timing.deadline_misses + (self.clock.missed if self.clock else 0)}"
        )

    def _status(self, k: int) -> None:
        line = self.status_line(k)
        self._say(line)
        if self._log is not None:  # once a second: the summary, and everything logged so far onto the disk
            self._write({"type": "summary", "k": k, "line": line})
            self._log.flush()

    def _log_chunk(self, event: str, record: ChunkRecord, k: int) -> None:
        self._write({"type": f"chunk_{event}", "k": k, **asdict(record)})
        if record.outcome in ("invalid", "error"):
            self._say(f"[tick {k}] chunk {record.seq} {record.outcome}: {record.reason}", newline=True)

    def _say(self, line: str, newline: bool = False) -> None:
        """The live status line (tqdm redraws it in place on a terminal); `newline` prints a message above it."""
        if self.status_stream is None:
            return
        if self._bar is None:
            self._open_status()
        if newline:
            self._bar.write(line, file=self.status_stream)
        else:
            self._bar.set_description_str(line, refresh=True)

    def _open_status(self) -> None:
        if self.status_stream is not None and self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=None, bar_format="{desc}", file=self.status_stream, dynamic_ncols=True, leave=True)

    def _open_log(self) -> None:
        path = self.config.log_path
        if path is None:
            return
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self._log = path.open("w", buffering=1 << 16)
        ex = self.executor.config
        self._write({"type": "start", "wall_time": time.time(), "policy": self.policy.description, "task": self.config.task,
                     "chunk": ex.chunk, "exec": ex.exec_steps, "blend": ex.blend, "engage_steps": ex.engage_steps,
                     "action_names": list(self.space.names), "controller": self.controller_name, "rate_hz": self.config.rate_hz})

    def _write(self, record: dict) -> None:
        if self._log is not None:
            self._log.write(json.dumps(record, default=str) + "\n")
