"""`LiveView`: the robot and its reference as 3-D body poses, the latency stages and the tracking error, in rerun.

A 50 Hz loop calls `log_tick` once per tick; that only copies the tick's arrays into a bounded queue
(a full queue drops the tick and counts it), so the loop never waits for rerun. A background thread
drains the queue every 1/`pose_hz` s: the scalars of every tick go out in one `send_columns` per
entity, the body poses of the newest tick only (3-D at `pose_hz`). Body poses come from the state or
frame when they carry them, else from the MJCF's kinematics (`FrameKinematics`).

Entities: `world/robot/{bodies,bones}`, `world/reference/{bodies,bones}` (3-D); `latency` (ms, one
series per stage, named as the loop's dict names them, NaN on a tick that lacks a stage), `tracking_error`
(series `body_position_m`, `joint_rms_rad`), `mode` (text); timelines `tick` (sequence) and
`robot_time` (the state's clock). Two `send_columns` per batch carry every scalar.
"""

from __future__ import annotations

import collections
import logging
import math
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from omniclone.embodiment.bodies import TRACKED_BODY_INDICES
from omniclone.embodiment.frame_kinematics import FrameKinematics
from omniclone.embodiment.state import RobotState
from omniclone.motion.frame import ReferenceFrame
from omniclone.viz.viewer import DEFAULT_GRPC_PORT, DEFAULT_HOST, DEFAULT_WEB_PORT, WebViewer

logger = logging.getLogger(__name__)

ROBOT_COLOR: tuple[int, int, int] = (255, 120, 0)  # orange
REFERENCE_COLOR: tuple[int, int, int] = (40, 140, 255)  # blue
BODY_RADIUS_M: float = 0.03
BONE_RADIUS_M: float = 0.012
LATENCY: str = "latency"  # entity of the latency stages (ms), one series per stage
TRACKING_ERROR: str = "tracking_error"
TRACKING_ERROR_SERIES: tuple[str, str] = ("body_position_m", "joint_rms_rad")  # tracked bodies' mean error; joints' RMS
EYE_POSITION_M: tuple[float, float, float] = (1.7, -1.7, 1.2)  # the 3-D view's eye at start (world frame; it can be moved)
EYE_TARGET_M: tuple[float, float, float] = (0.0, 0.0, 0.6)


@dataclass
class LiveViewConfig:
    application: str = "omniclone"
    serve: bool = True  # serve rerun's web viewer on `host` (loopback) and log to it
    host: str = DEFAULT_HOST
    web_port: int = DEFAULT_WEB_PORT
    grpc_port: int = DEFAULT_GRPC_PORT
    save_path: Path | None = None  # also write everything to this .rrd
    pose_hz: float = 15.0  # 3-D poses (and the batches of scalars) this often
    max_queued_ticks: int = 250  # ticks waiting for the logging thread beyond this are dropped (5 s at 50 Hz)
    # SCHED_FIFO priority of the logging thread (0: normal). Give a real-time loop's view one a little below the
    # loop's: at normal priority, a logging thread that other processes preempt while it holds the GIL makes the
    # loop wait for it (priority inversion); below the loop, the loop still preempts it for the CPU.
    thread_priority: int = 0

    def __post_init__(self) -> None:
        if not self.pose_hz > 0:
            raise ValueError(f"live view: pose rate must be positive, got {self.pose_hz}")
        if not self.serve and self.save_path is None:
            raise ValueError("live view: neither served nor saved (give serve=True or a save path)")


@dataclass
class _Tick:
    index: int
    time_s: float
    robot: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]  # root pos, root quat, joints, body pos
    reference: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None] | None
    latency_ms: Mapping[str, float | None] | None
    mode: str | None


def _pose(x: RobotState | ReferenceFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    body = None if x.body_pos is None else np.array(x.body_pos, dtype=np.float64)
    return (np.array(x.root_pos, dtype=np.float64), np.array(x.root_quat, dtype=np.float64),
            np.array(x.joint_pos, dtype=np.float64), body)


def _finite(value: float | None) -> float:
    return float(value) if value is not None and math.isfinite(value) else math.nan


class LiveView:
    """Per-tick logging of a 50 Hz loop to rerun (served on loopback and/or saved), off the loop's thread."""

    def __init__(self, config: LiveViewConfig) -> None:
        import rerun as rr

        self.config = config
        self._rr = rr
        self.rec = rr.RecordingStream(config.application)
        self.viewer: WebViewer | None = None
        self.url: str | None = None
        self._queue: collections.deque[_Tick] = collections.deque()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._kinematics: FrameKinematics | None = None  # built by open(), then used by the logging thread only
        self._bones: np.ndarray | None = None
        self._last_mode: str | None = None
        self._styled: set[str] = set()  # entities whose static colours, radii or series names are out
        self._stages: tuple[str, ...] | None = None  # the latency series, in order
        self.queued = 0
        self.dropped = 0  # ticks the loop offered while the queue was full
        self.logged_ticks = 0
        self.logged_poses = 0
        self.batch_ms: list[float] = []  # the logging thread's time per batch
        self.priority = "normal priority"  # the logging thread's scheduling

    # -- lifecycle (the caller's thread, before and after the loop) -----------------------------------

    def open(self) -> str | None:
        """Start the viewer (when served), the sinks and the logging thread; returns the viewer's URL or None.

        Call it from the thread that starts the loop, not from a real-time control thread (a thread it
        starts would inherit that priority)."""
        rr, cfg = self._rr, self.config
        sinks = []
        if cfg.serve:
            self.viewer = WebViewer(cfg.host, cfg.web_port, cfg.grpc_port)
            self.url = self.viewer.start()
            sinks.append(rr.GrpcSink(self.viewer.data_url))
        if cfg.save_path is not None:
            sinks.append(rr.FileSink(str(cfg.save_path)))
        rr.set_sinks(*sinks, recording=self.rec)
        rr.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, recording=self.rec)
        rr.send_blueprint(self.blueprint(), recording=self.rec)
        self._kin()  # the MuJoCo model now, not in the logging thread's first batch while the loop runs
        self._thread = threading.Thread(target=self._run, name="omniclone-live-view", daemon=True)
        self._thread.start()
        return self.url

    def close(self) -> None:
        """Log what is queued, flush the sinks, stop the thread and the viewer."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
            self._thread = None
        self.rec.flush()
        self.rec.disconnect()
        if self.viewer is not None:
            self.viewer.close()
            self.viewer = None

    def __enter__(self) -> "LiveView":
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- the loop's per-tick hook ---------------------------------------------------------------------

    def log_tick(self, tick: int, state: RobotState, reference: ReferenceFrame | None = None,
                 latency_ms: Mapping[str, float | None] | None = None, *, mode: str | None = None) -> None:
        """Queue tick `tick`: the robot's state, the reference it tracked, latency stages (ms) and the loop's mode.

        Copies the arrays it keeps (the loop may reuse its objects); never blocks."""
        if len(self._queue) >= self.config.max_queued_ticks:
            self.dropped += 1
            return
        self._queue.append(_Tick(tick, float(state.time), _pose(state), None if reference is None else _pose(reference),
                                 None if latency_ms is None else dict(latency_ms), mode))
        self.queued += 1

    def stats(self) -> dict[str, float | int | str | None]:
        """Counters of the view: ticks queued, dropped, logged; 3-D poses logged; the logging thread's batch time."""
        b = np.asarray(self.batch_ms) if self.batch_ms else None
        return {"url": self.url, "queued": self.queued, "dropped": self.dropped, "logged_ticks": self.logged_ticks,
                "logged_poses": self.logged_poses,
                "batch_ms_p50": None if b is None else float(np.percentile(b, 50)),
                "batch_ms_max": None if b is None else float(b.max())}

    # -- the logging thread ---------------------------------------------------------------------------

    def _run(self) -> None:
        if self.config.thread_priority > 0:
            from omniclone.runtime.rate import set_realtime_priority

            self.priority = set_realtime_priority(self.config.thread_priority)
        period = 1.0 / self.config.pose_hz
        while True:
            stopping = self._stop.wait(period)
            ticks = []
            while self._queue:
                ticks.append(self._queue.popleft())
            if ticks:
                t0 = time.perf_counter()
                try:
                    self._log_batch(ticks)
                except Exception:  # noqa: BLE001 - the view must never take the loop down
                    logger.exception("live view: a batch of %d ticks could not be logged", len(ticks))
                self.batch_ms.append((time.perf_counter() - t0) * 1e3)
            if stopping:
                return

    def _bodies(self, pose) -> np.ndarray:
        root_pos, root_quat, joints, body = pose
        if body is not None:
            return body
        return self._kin().body_poses(root_pos, root_quat, joints)[0]

    def _kin(self) -> FrameKinematics:
        if self._kinematics is None:
            self._kinematics = FrameKinematics()
            parents = self._kinematics.body_parents()
            self._bones = np.array([(p, c) for c, p in enumerate(parents) if p >= 0], dtype=np.int64)
        return self._kinematics

    def _log_batch(self, ticks: list[_Tick]) -> None:
        rr, rec = self._rr, self.rec
        idx = np.array([t.index for t in ticks], dtype=np.int64)
        times = np.array([t.time_s for t in ticks], dtype=np.float64)

        time_columns: dict[tuple[int, ...], list] = {}  # entities logged on the same ticks share their time columns

        def columns(entity: str, rows: list[int], values: np.ndarray) -> None:
            if not rows:
                return
            key = tuple(rows)
            if key not in time_columns:
                sel = np.asarray(rows)
                time_columns[key] = [rr.TimeColumn("tick", sequence=idx[sel]), rr.TimeColumn("robot_time", duration=times[sel])]
            rr.send_columns(entity, indexes=time_columns[key], columns=rr.Scalars.columns(scalars=values), recording=rec)

        # tracking error of every tick with a reference: one entity, two series
        rows, errors = [], []
        robot_bodies = {}
        for i, t in enumerate(ticks):
            if t.reference is None:
                continue
            rb, fb = self._bodies(t.robot), self._bodies(t.reference)
            robot_bodies[i] = rb
            rows.append(i)
            errors.append((float(np.linalg.norm(rb[TRACKED_BODY_INDICES] - fb[TRACKED_BODY_INDICES], axis=1).mean()),
                           float(np.sqrt(np.mean((t.robot[2] - t.reference[2]) ** 2)))))
        if rows and TRACKING_ERROR not in self._styled:
            rr.log(TRACKING_ERROR, rr.SeriesLines(names=list(TRACKING_ERROR_SERIES)), static=True, recording=rec)
            self._styled.add(TRACKING_ERROR)
        columns(TRACKING_ERROR, rows, np.asarray(errors))
        # latency stages: one entity, one series per stage (named by the first tick that has any); NaN where absent
        rows, values = [], []
        for i, t in enumerate(ticks):
            if t.latency_ms is None:
                continue
            if self._stages is None:
                self._stages = tuple(t.latency_ms)
                rr.log(LATENCY, rr.SeriesLines(names=list(self._stages)), static=True, recording=rec)
            rows.append(i)
            values.append([_finite(t.latency_ms.get(name)) for name in self._stages])
        columns(LATENCY, rows, np.asarray(values))
        # the mode when it changes
        last = ticks[-1]
        for t in ticks:
            if t.mode is not None and t.mode != self._last_mode:
                self._last_mode = t.mode
                rr.set_time("tick", sequence=t.index, recording=rec)
                rr.set_time("robot_time", duration=t.time_s, recording=rec)
                rr.log("mode", rr.TextLog(t.mode), recording=rec)
        # 3-D: the newest tick's poses
        rr.set_time("tick", sequence=last.index, recording=rec)
        rr.set_time("robot_time", duration=last.time_s, recording=rec)
        newest = robot_bodies.get(len(ticks) - 1)
        self._log_body("world/robot", newest if newest is not None else self._bodies(last.robot), ROBOT_COLOR)
        if last.reference is not None:
            self._log_body("world/reference", self._bodies(last.reference), REFERENCE_COLOR)
        self.logged_ticks += len(ticks)
        self.logged_poses += 1

    def _log_body(self, entity: str, body_pos: np.ndarray, color: tuple[int, int, int]) -> None:
        """The 30 links as points and the MJCF's parent-child bones as segments, world frame (style logged once, static)."""
        rr, rec = self._rr, self.rec
        self._kin()
        if entity not in self._styled:
            rr.log(f"{entity}/bodies", rr.Points3D.from_fields(radii=BODY_RADIUS_M, colors=color), static=True, recording=rec)
            rr.log(f"{entity}/bones", rr.LineStrips3D.from_fields(radii=BONE_RADIUS_M, colors=color), static=True, recording=rec)
            self._styled.add(entity)
        rr.log(f"{entity}/bodies", rr.Points3D.from_fields(positions=body_pos), recording=rec)
        rr.log(f"{entity}/bones", rr.LineStrips3D.from_fields(strips=body_pos[self._bones]), recording=rec)

    # -- layout ---------------------------------------------------------------------------------------

    def blueprint(self):
        """The 3-D view of robot and reference beside the latency and tracking-error plots; side panels collapsed."""
        import rerun.blueprint as rrb

        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial3DView(origin="world", name="robot (orange) and reference (blue)",
                                  eye_controls=rrb.EyeControls3D(position=EYE_POSITION_M, look_target=EYE_TARGET_M)),
                rrb.Vertical(
                    rrb.TimeSeriesView(origin=LATENCY, name="latency stages (ms)"),
                    rrb.TimeSeriesView(origin=TRACKING_ERROR, name="tracking error (m, rad)"),
                    rrb.TextLogView(origin="mode", name="mode"),
                    row_shares=[3, 3, 1],
                ),
                column_shares=[3, 2],
            ),
            collapse_panels=True,
        )
