"""The closed loop of `omniclone vla-serve`: camera + state + task -> chunk -> FK -> tracker -> robot, at 50 Hz.

One control thread runs the runtime's loop kernel (`runtime.loop`) on absolute deadlines, under
SCHED_FIFO where the system permits; this module is its reference provider (`VLAReference`):
record the observation, hand the inference thread a snapshot when the executor asks for the next
chunk, take in finished chunks, and give the tracker the executor's reference window. The kernel
runs the tracker, applies the target limits (`runtime.safety.TargetLimits`) and writes them.
Nothing in a tick waits for inference; a failing controller holds the last targets. The loop
prints a status line once a second (chunk age, inference latency, executed steps) and writes a
JSONL log: a start record, every tick, every chunk, the summaries and the final report.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from omniclone.collect.layout import state_vector
from omniclone.controller.base import Controller
from omniclone.embodiment import head as H
from omniclone.embodiment.actuation import actuation_of
from omniclone.embodiment.state import RobotState
from omniclone.embodiment.timing import POLICY_HZ
from omniclone.motion.frame import ReferenceFrame
from omniclone.runtime.backend import RobotBackend
from omniclone.runtime.loop import LoopKernel, TickRecord
from omniclone.runtime.rate import DEFAULT_SPIN_S, FixedRateClock, Tick, frozen_heap, loop_thread
from omniclone.runtime.report import LoopStats, StatusLog, percentiles
from omniclone.runtime.safety import TargetLimits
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


class VLAReference:
    """The kernel's reference provider for `vla-serve`: observations to the inference thread, chunks through the executor."""

    def __init__(self, server: VLAServer) -> None:
        self.server = server

    @property
    def mode(self) -> str:
        return self.server.executor.mode

    def begin(self, state: RobotState, hands: np.ndarray, horizon: int) -> list[ReferenceFrame]:
        self.server.executor.start(0, state, hands)
        return self.server.executor.step(0, state)

    def reference(self, tick: Tick, state: RobotState, hands: np.ndarray, horizon: int) -> list[ReferenceFrame]:
        srv = self.server
        executor, k = srv.executor, tick.index
        frame = srv.backend.camera.latest() if srv.backend.camera is not None else None
        head = state.head_pos if state.head_pos is not None else H.HEAD_DEFAULT
        srv.history.push(k, state.time, state_vector(state.joint_pos, hands, state.imu_quat, head), None if frame is None else frame.image)
        for result in srv.worker.poll():
            executor.receive(result, k)
        window = executor.step(k, state)
        for event, record in executor.drain_events():
            srv._log_chunk(event, record, k)
        if executor.wants_request(k) and srv.worker.submit(srv._seq, srv.history.snapshot(srv.policy.observation_offsets, srv.config.task)):
            executor.requested()
            srv._seq += 1
        return window

    def restart_controller(self) -> bool:
        return False

    def finish(self, record: TickRecord) -> None:
        srv, tick = self.server, record.tick
        k = tick.index
        if srv.view is not None and record.window is not None:
            lat = srv.executor.stats.latency_s
            srv.view.log_tick(k, record.state, record.window[0], {"tick_work": record.work_ns / 1e6, "wake_late": tick.lateness_ns / 1e6,
                                                                  "inference": lat[-1] * 1e3 if lat else None}, mode=srv.executor.mode)
        if srv.out.logging and srv.config.log_ticks:
            active = srv.executor.active
            rec = {"type": "tick", "k": k, "late_us": round(tick.lateness_ns / 1e3, 1), "work_us": round(record.work_ns / 1e3, 1),
                   "mode": srv.executor.mode, "chunk": None if active is None else active.seq,
                   "step": None if active is None else k - active.obs_tick}
            if record.deadline_missed or tick.missed:
                rec["missed"] = int(record.deadline_missed) + tick.missed
            srv.out.write(rec)
        if (k + 1) % srv.status_every == 0:
            srv.out.status(srv.status_line(k), {"k": k})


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
        self.dt = 1.0 / cfg.rate_hz
        self.space = ActionSpace(policy.action_names)
        self.executor = ChunkExecutor(cfg.executor, self.space, int(getattr(controller, "horizon", 0)), bridge=bridge, dt=self.dt)
        self.history = ObservationHistory(history_depth(policy.observation_offsets))
        self.worker = InferenceWorker(policy)
        self.stats = LoopStats()
        self.kernel = LoopKernel(backend, controller, VLAReference(self), TargetLimits(actuation=actuation_of(controller)), observers=[self.stats])
        self.out = StatusLog(cfg.log_path, status_stream)
        self.status_every = max(1, int(round(cfg.status_every_s * cfg.rate_hz)))
        self.clock: FixedRateClock | None = None
        self.priority_set = False
        self.fault: BaseException | None = None
        self._seq = 0
        self._report: dict | None = None

    # -- running --------------------------------------------------------------------------------------

    def run(self, duration_s: float | None = None, stop: threading.Event | None = None) -> dict:
        """Serve until `duration_s` passes or `stop` is set (Ctrl-C sets it); returns the final report."""
        stop = stop if stop is not None else threading.Event()
        self._wait_for_camera()
        # Threads started by the control thread would inherit its real-time priority: start the others here.
        self.worker.start()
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
        try:
            with loop_thread(cfg.realtime_priority, cfg.switch_interval_s, "vla control") as priority:
                self.priority_set = priority.startswith("SCHED_FIFO")
                self.out.open(self._start_record())
                self.kernel.prime()
                with frozen_heap():
                    self.clock = self.kernel.pacer = FixedRateClock(cfg.rate_hz, spin_s=cfg.spin_s)
                    self.kernel.run(duration_s, stop)
        finally:
            self._report = self.report()
            self.out.close(self._report, self.status_line(self.clock.index if self.clock else 0))

    # -- reporting -------------------------------------------------------------------------------------

    def report(self) -> dict:
        ex, st, timing, clock = self.executor, self.executor.stats, self.stats, self.clock
        executed = [r.executed for r in st.records if r.outcome == "executed"]
        ages = [r.first_step * self.dt * 1e3 for r in st.records if r.outcome == "executed"]
        lat = [1e3 * v for v in st.latency_s]
        work = percentiles(timing.work_ms, 50, 99)
        late = percentiles(timing.late_ms, 99)
        lat_p = percentiles(lat, 50, 95)
        fk = percentiles(st.fk_ms, 50, 99)
        age = percentiles(ages, 50)
        return {
            "policy": self.policy.description,
            "action_columns": self.space.dim,
            "chunk": ex.config.chunk,
            "exec": ex.config.exec_steps,
            "blend": ex.config.blend,
            "controller": self.controller_name,
            "rate_hz": self.config.rate_hz,
            "realtime_priority": self.priority_set,
            "ticks": timing.ticks,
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
            "controller_errors": self.kernel.errors.errors,
            "last_controller_error": self.kernel.errors.last_error,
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
            f"miss {self.stats.deadline_misses + (self.clock.missed if self.clock else 0)}"
        )

    def _log_chunk(self, event: str, record: ChunkRecord, k: int) -> None:
        self.out.write({"type": f"chunk_{event}", "k": k, **asdict(record)})
        if record.outcome in ("invalid", "error"):
            self.out.say(f"[tick {k}] chunk {record.seq} {record.outcome}: {record.reason}", newline=True)

    def _start_record(self) -> dict:
        ex = self.executor.config
        return {"policy": self.policy.description, "task": self.config.task, "chunk": ex.chunk, "exec": ex.exec_steps, "blend": ex.blend,
                "engage_steps": ex.engage_steps, "action_names": list(self.space.names), "controller": self.controller_name,
                "rate_hz": self.config.rate_hz}
