"""The receding-horizon chunk executor: which reference the tracker follows at every 50 Hz tick.

Time is counted in control ticks. A chunk predicted from the observation of tick k_obs holds the
commands for ticks k_obs, k_obs + 1, ...; by the time it arrives some of those ticks are past, so
it is entered at step i0 = now - k_obs (never at its step 0: a late chunk entered at 0 is the
"jump back" GR00T users see at chunk boundaries) and a chunk with nothing left for now or later
(i0 >= its length) is stale and skipped.

Schedule (chunk length N, executed steps E, both configurable, default 16 / 8):
- each chunk runs exactly E ticks, then the next one takes over — provided it has arrived;
  a chunk that runs out of steps first (it arrived very late) hands over as soon as a new one exists;
- the next chunk is requested while the current one still has work: when its executed steps reach
  E - ceil(latency / period) - margin, latency being the longest of the last few inference times
  (back to back when inference takes longer than E periods). The request is a snapshot the
  inference thread works on; the control loop never waits for it;
- between chunks, and when no chunk comes, the robot holds the last step of the plan (zero-order
  hold, velocities zero); after `hold_timeout_steps` more it ramps to the safe standing pose.

Blending at a boundary (method): at the switch tick t the plan in force still predicts the next
ticks (the previous chunk's overlap, or its held last step). The new plan is a cross-fade over
K ticks, p(t + j) = (1 - w_j) old(t + j) + w_j new(t + j) with w_j = smoothstep((j + 1) / (K + 1)):
positions linearly, the pelvis orientation by slerp. K is the overlap: the blend length (default
N - E), shortened to the steps the old chunk still predicts, so a fade only mixes two predictions
of the same ticks (two chunks that agree give exactly their common motion); when the old chunk is
already used up and the robot holds its last step, the fade starts from that held pose. The first
step already moves toward the new chunk (w_0 > 0), the fade ends with zero slope, and because
`old` is the plan actually in force (itself possibly mid-fade) the reference stays continuous
across any sequence of switches. The first chunk after start-up or a safe hold is engaged by a
second fade on top, from the pose held then to the chunk plans over `engage_steps` ticks, at a
pace the chunks switching meanwhile do not change. Columns the policy does not predict continue
the old plan. Each new plan goes through forward kinematics once
(`FKBridge`), so the tracker receives body poses of the blended configuration itself.
"""

from __future__ import annotations

import collections
import math
import time
from dataclasses import dataclass, field

import numpy as np

from omniclone import rotations as rot
from omniclone.collect.layout import default_command, state_vector
from omniclone.embodiment import head as H
from omniclone.embodiment.state import RobotState
from omniclone.embodiment.timing import POLICY_DT
from omniclone.motion.frame import ReferenceFrame
from omniclone.runtime.reference import smoothstep
from omniclone.vla.action_space import WAIST_QUAT, ActionSpace, command_plan_vector
from omniclone.vla.fk_bridge import FKBridge, at_rest
from omniclone.vla.validate import ChunkError, ChunkLimits, validate_chunk

WAITING, TRACKING, HOLDING, SAFE = "waiting", "tracking", "holding", "safe-hold"


@dataclass(frozen=True)
class ExecutorConfig:
    chunk: int = 16  # steps of each chunk used (a policy predicting more is truncated)
    exec_steps: int = 8  # ticks each chunk runs before the next takes over
    blend_steps: int | None = None  # cross-fade length at a boundary (None: chunk - exec_steps; 0: hard switch)
    engage_steps: int = 25  # fade-in of the first chunk after start-up or a safe hold (0.5 s)
    hold_timeout_steps: int = 25  # ticks holding past the plan's end before ramping to the safe standing pose
    safe_ramp_steps: int = 50  # ticks of that ramp
    latency_margin_steps: int = 1  # request this many ticks earlier than the latency alone says
    latency_window: int = 5  # inference times the request schedule looks back on

    def __post_init__(self) -> None:
        if not 1 <= self.exec_steps <= self.chunk:
            raise ValueError(f"exec steps must be between 1 and the chunk length {self.chunk}, got {self.exec_steps}")
        if self.blend_steps is not None and self.blend_steps < 0:
            raise ValueError(f"blend steps must be >= 0, got {self.blend_steps}")
        for name in ("engage_steps", "hold_timeout_steps", "latency_margin_steps"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.safe_ramp_steps < 1 or self.latency_window < 1:
            raise ValueError("safe_ramp_steps and latency_window must be at least 1")

    @property
    def blend(self) -> int:
        return self.chunk - self.exec_steps if self.blend_steps is None else self.blend_steps


@dataclass
class ChunkResult:
    """What the inference thread hands back for one request."""

    seq: int
    obs_tick: int  # the tick whose observation the chunk was predicted from
    actions: np.ndarray | None  # (steps, policy action dim)
    latency_s: float
    error: str | None = None


@dataclass
class ChunkRecord:
    """One chunk's life in the executor (for statistics and the log)."""

    seq: int
    obs_tick: int
    arrival_tick: int
    latency_s: float
    outcome: str = "pending"  # executed | stale | invalid | error | superseded
    reason: str = ""
    start_tick: int | None = None
    first_step: int | None = None  # i0, the chunk step entered at the switch
    blend: int = 0
    executed: int = 0  # ticks that followed one of this chunk's own steps
    fk_ms: float = 0.0


@dataclass
class ExecutorStats:
    requests: int = 0
    received: int = 0
    executed_chunks: int = 0
    stale: int = 0
    invalid: int = 0
    errors: int = 0
    superseded: int = 0
    executed_steps: int = 0
    held_ticks: int = 0  # ticks past the end of the plan (zero-order hold)
    safe_holds: int = 0
    last_reason: str = ""
    records: list[ChunkRecord] = field(default_factory=list)
    latency_s: list[float] = field(default_factory=list)
    fk_ms: list[float] = field(default_factory=list)


def blend_plans(old: np.ndarray, new: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """(1 - w) old + w new per row; slerp for the pelvis orientation; a column absent (NaN) on one side takes the other."""
    w = weight[:, None]
    out = (1.0 - w) * old + w * new
    out[:, WAIST_QUAT] = rot.quat_canonical(rot.quat_slerp(old[:, WAIST_QUAT], new[:, WAIST_QUAT], weight))
    missing_old, missing_new = np.isnan(old), np.isnan(new)
    out[missing_old] = new[missing_old]
    out[missing_new & ~missing_old] = old[missing_new & ~missing_old]
    return out


def fade_weights(length: int, blend: int) -> np.ndarray:
    """w_j = smoothstep((j + 1) / (blend + 1)) for j < blend, then 1."""
    return np.array([smoothstep((j + 1) / (blend + 1)) if j < blend else 1.0 for j in range(length)])


def state_plan_vector(state: RobotState, hands: np.ndarray) -> np.ndarray:
    """Where the robot is, as a plan vector (what it holds before the first chunk)."""
    head = state.head_pos if state.head_pos is not None else H.HEAD_DEFAULT
    return command_plan_vector(state_vector(state.joint_pos, hands, state.imu_quat, head))


class ChunkExecutor:
    """Single-threaded: the control loop calls `start` once, then `receive` / `step` / `wants_request` each tick."""

    def __init__(self, config: ExecutorConfig, space: ActionSpace, horizon: int, *, bridge: FKBridge | None = None,
                 limits: ChunkLimits | None = None, dt: float = POLICY_DT) -> None:
        self.config = config
        self.space = space
        self.horizon = int(horizon)
        self.dt = float(dt)
        self.bridge = bridge if bridge is not None else FKBridge(dt)
        self.limits = limits if limits is not None else ChunkLimits.g1(dt)
        self.stats = ExecutorStats()
        self.mode = WAITING
        self.active: ChunkRecord | None = None
        self._active_end = -1  # last tick that follows one of the active chunk's own steps
        self._pending: tuple[np.ndarray, ChunkRecord] | None = None
        self._in_flight = False
        self._engage_from: np.ndarray | None = None  # the pose an engagement fades from
        self._engage_start = 0
        self._latencies: collections.deque[float] = collections.deque(maxlen=config.latency_window)
        self._plan = np.zeros((0, 0))
        self._raw = self._plan
        self._plan_start = 0
        self._frames: list[ReferenceFrame] = []
        self._last_frame: ReferenceFrame | None = None
        self._events: list[tuple[str, ChunkRecord]] = []  # ("dropped" | "started" | "done", chunk) since the last drain

    # -- the control loop's calls ------------------------------------------------------------------

    def start(self, tick: int, state: RobotState, hands: np.ndarray) -> None:
        """Hold the robot where it stands until the first chunk arrives."""
        self._set_plan(tick, state_plan_vector(state, hands)[None], state)
        self.mode = WAITING

    def receive(self, result: ChunkResult, tick: int) -> ChunkRecord:
        """Take one inference result: an error or a bad chunk is dropped (the plan in force stays)."""
        self._in_flight = False
        st = self.stats
        st.received += 1
        record = ChunkRecord(result.seq, result.obs_tick, tick, result.latency_s)
        st.records.append(record)
        st.latency_s.append(result.latency_s)
        self._latencies.append(result.latency_s)
        if result.error is not None or result.actions is None:
            record.outcome, record.reason = "error", result.error or "no actions"
            st.errors += 1
            st.last_reason = f"inference failed: {record.reason}"
            self._events.append(("dropped", record))
            return record
        try:
            actions = validate_chunk(result.actions, self.space, self.config.chunk, self.limits)[: self.config.chunk]
        except ChunkError as exc:
            record.outcome, record.reason = "invalid", str(exc)
            st.invalid += 1
            st.last_reason = f"chunk dropped: {exc}"
            self._events.append(("dropped", record))
            return record
        if self._pending is not None:
            self._pending[1].outcome = "superseded"
            st.superseded += 1
            self._events.append(("dropped", self._pending[1]))
        self._pending = (actions, record)
        return record

    def step(self, tick: int, state: RobotState) -> list[ReferenceFrame]:
        """The reference window for this tick: frames for tick, tick + 1, ..., tick + horizon."""
        if self._pending is not None and self._due_for_switch(tick):
            self._switch(tick, state)
        plan_end = self._plan_start + len(self._plan) - 1
        if self.mode in (TRACKING, HOLDING) and tick > plan_end + self.config.hold_timeout_steps:
            self._to_safe_pose(tick, state)
        window = self._window(tick)
        active = self.active
        if active is not None and self._plan_start <= tick <= self._active_end:
            active.executed += 1
            self.stats.executed_steps += 1
        elif self.mode in (TRACKING, HOLDING):
            self.mode = HOLDING
            self.stats.held_ticks += 1
        self._last_frame = window[0]
        return window

    def wants_request(self, tick: int) -> bool:
        """Whether to send the inference thread this tick's observation now."""
        if self._in_flight or self._pending is not None:
            return False
        active = self.active
        if active is None or tick >= self._active_end:
            return True
        # Requested at the tick with m steps executed, the chunk takes over E - m + 1 ticks later.
        lead = max(1, math.ceil(self.latency_estimate_s / self.dt - 1e-9) + self.config.latency_margin_steps)
        return active.executed >= self.config.exec_steps + 1 - lead

    def requested(self) -> None:
        self._in_flight = True
        self.stats.requests += 1

    def drain_events(self) -> list[tuple[str, ChunkRecord]]:
        """("dropped" | "started" | "done", chunk) for every chunk whose fate changed since the last call (for the log)."""
        events, self._events = self._events, []
        return events

    # -- state for status lines ---------------------------------------------------------------------

    @property
    def latency_estimate_s(self) -> float:
        return max(self._latencies) if self._latencies else 0.0

    def chunk_age_ticks(self, tick: int) -> int | None:
        """Ticks since the observation behind the reference in force (None before the first chunk)."""
        return None if self.active is None else tick - self.active.obs_tick

    # -- internals ------------------------------------------------------------------------------------

    def _due_for_switch(self, tick: int) -> bool:
        active = self.active
        return active is None or active.executed >= self.config.exec_steps or tick > self._active_end

    def _plan_rows(self, plan: np.ndarray, tick: int, length: int) -> np.ndarray:
        """Rows of a plan starting at `_plan_start` for ticks tick .. tick + length - 1, its last row held beyond its end."""
        idx = np.clip(np.arange(tick, tick + length) - self._plan_start, 0, len(plan) - 1)
        return plan[idx]

    def _switch(self, tick: int, state: RobotState) -> None:
        actions, record = self._pending
        self._pending = None
        first = tick - record.obs_tick
        if first >= len(actions):
            record.outcome, record.reason = "stale", f"{first} ticks old at its turn, {len(actions)} steps long"
            self.stats.stale += 1
            self.stats.last_reason = f"stale chunk skipped ({record.reason})"
            self._events.append(("dropped", record))
            return
        first = max(first, 0)
        cfg = self.config
        if self.mode in (WAITING, SAFE):  # engage: from the pose held now, whatever later chunks do
            self._engage_from = self._plan_rows(self._plan, tick, 1)[0]
            self._engage_start = tick
            blend = 0
        else:
            overlap = self._active_end - tick + 1  # steps the old chunk still predicts from now on
            blend = cfg.blend if overlap <= 0 else min(cfg.blend, overlap)
        engage_left = self._engage_start + cfg.engage_steps - tick if self._engage_from is not None else 0
        if engage_left <= 0:
            self._engage_from = None
        remaining = len(actions) - first
        length = max(remaining, blend, engage_left, 1)
        old = self._plan_rows(self._raw, tick, length)
        steps = actions[np.minimum(np.arange(first, first + length), len(actions) - 1)]
        if self.space.has_base_velocity and not self.space.has_waist_quat:
            fill = old.copy()
            fill[:, WAIST_QUAT] = old[0, WAIST_QUAT]  # the heading turns from where it is now
            new = self.bridge.heading_integrated(self.space.expand(steps, fill))
        else:
            new = self.space.expand(steps, old)
        raw = blend_plans(old, new, fade_weights(length, blend))
        plan = raw
        if self._engage_from is not None:
            done = tick - self._engage_start  # engagement ticks already behind
            alpha = np.array([smoothstep((done + j + 1) / (cfg.engage_steps + 1)) for j in range(length)])
            plan = blend_plans(np.repeat(self._engage_from[None], length, 0), raw, alpha)
        start = time.perf_counter()
        self._set_plan(tick, plan, state, raw)
        record.fk_ms = 1e3 * (time.perf_counter() - start)
        self.stats.fk_ms.append(record.fk_ms)
        record.outcome, record.start_tick, record.first_step, record.blend = "executed", tick, first, blend
        self.stats.executed_chunks += 1
        if self.active is not None:
            self._events.append(("done", self.active))
        self._events.append(("started", record))
        self.active = record
        self._active_end = tick + remaining - 1
        self.mode = TRACKING

    def _to_safe_pose(self, tick: int, state: RobotState) -> None:
        current = self._plan_rows(self._plan, tick, 1)[0]
        yaw = float(rot.quat_yaw(current[WAIST_QUAT]))
        target = command_plan_vector(default_command(yaw).to_vector())
        n = self.config.safe_ramp_steps
        w = fade_weights(n + 1, n)
        self._set_plan(tick, blend_plans(np.repeat(current[None], n + 1, 0), np.repeat(target[None], n + 1, 0), w), state)
        self._engage_from = None
        if self.active is not None:
            self._events.append(("done", self.active))
        self.active = None
        self._active_end = -1
        self.mode = SAFE
        self.stats.safe_holds += 1
        self.stats.last_reason = f"no usable chunk for {self.config.hold_timeout_steps} ticks past the plan: safe standing pose"

    def _set_plan(self, tick: int, plan: np.ndarray, state: RobotState, raw: np.ndarray | None = None) -> None:
        """Make `plan` (rows for tick, tick + 1, ...) the plan in force; `raw` is it before the engagement fade."""
        self._frames = self.bridge.references(plan, state.time, np.asarray(state.root_pos)[:2], self._last_frame)
        self._plan = plan
        self._raw = plan if raw is None else raw
        self._plan_start = tick

    def _window(self, tick: int) -> list[ReferenceFrame]:
        frames = self._frames
        out = []
        for k in range(self.horizon + 1):
            i = tick + k - self._plan_start
            if i < len(frames):
                out.append(frames[max(i, 0)])
            else:
                last = frames[-1]
                out.append(at_rest(last, last.time + (i - len(frames) + 1) * self.dt))
        return out
