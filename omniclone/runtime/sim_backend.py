"""Back-end `sim`: the G1 in MuJoCo (`G1Sim`) with its head camera rendered at 30 Hz, like the D455.

Physics: each `write_targets` holds the PD targets for one 20 ms period (4 physics steps of 5 ms,
PD at physics rate), so the robot clock is simulation time. Camera: a capture is due every
1/30 s of simulation time; it happens at the first physics step at or after that instant (capture
times fall on the 5 ms physics grid, within 5 ms of the nominal 30 Hz instants, and are stamped
exactly). The control thread only copies the pose (qpos) at a capture; a camera thread hands it to
a render worker process (`omniclone.sim.render_process`, its own `MjData` and GL context) and waits
for the image. In a process of its own, rendering (~15 ms with OSMesa) never holds this process's
GIL, which held a control tick up by up to 7 ms when the camera rendered in a thread here
(`camera_process=False` keeps that mode). Captures wait in a queue of 3; when the renderer falls
that far behind the oldest is dropped and counted (the camera then delivers fewer frames, as a
real one would under load). The worker runs at normal priority on purpose: a real-time renderer
would preempt the threads of this process that hold the GIL while the control thread waits for it
(measured: more deadline misses under load, not fewer).

Episode reset (`reset_pose`, from the control thread between two ticks): the sim is put into the
given pose at rest, its clock moved on by one control period (so the new pose is strictly later
than every earlier capture), and a head-camera frame is captured at once: samples of the new pose
are never blended with images of the old one.

Hands: in a task scene (`scene`) the two Inspire-like hands have physical fingers, position-controlled
from the 12 closures, and grasp by contact (`embodiment.hand_model`). In the empty scene the G1's MJCF
has no hands, so they are simulated as commanded-position actuators with a first-order response,
h' = (u - h) / tau (tau = `hand_time_constant_s`).

Task scenes: each episode has its own layout (`embodiment.task_layout.sample_layout(scene, seed)`),
applied at connect and by `reset_pose(frame, layout)`; furniture and target move in the model, so
every capture carries them to the render worker (`sim.render_process.scene_pose`). `task_outcome()`
scores the episode by the scene's success rule (`sim.task_success`).
"""

from __future__ import annotations

import collections
import os
import threading
import time
from typing import Any

import mujoco
import numpy as np

from omniclone.runtime.camera import CameraFrame, FrameTimeline
from omniclone.runtime.rate import raise_thread_priority
from omniclone.runtime.safety import Targets
from omniclone.runtime.synthetic_camera import synthetic_frame
from omniclone.embodiment import head as H
from omniclone.embodiment.hands import HAND_DEFAULT
from omniclone.embodiment.state import RobotState
from omniclone.embodiment.actuation import MJLAB_ACTUATION, ActuationModel
from omniclone.embodiment.task_layout import EMPTY_SCENE, TaskLayout, check_scene_name, sample_layout
from omniclone.embodiment.task_scene import task_geom_ids
from omniclone.embodiment.timing import CAMERA_HZ, POLICY_DT
from omniclone.motion.frame import ReferenceFrame
from omniclone.sim.g1sim import FALL_HEIGHT_M, G1Sim, G1SimConfig
from omniclone.sim.render_process import RenderProcess, scene_pose
from omniclone.sim.task_success import TaskOutcome, task_outcome


CAMERA_MODES: tuple[str, ...] = ("render", "synthetic", "none")
SIM_CLOCKS: tuple[str, ...] = ("wall", "lockstep")  # see OmniCloneG1Config.sim_clock


class FirstOrderHands:
    """Two commanded-position hands: each joint approaches its target with time constant tau."""

    def __init__(self, tau: float) -> None:
        self.tau = tau
        self.pos = HAND_DEFAULT.copy()

    def step(self, target: np.ndarray, dt: float) -> None:
        gain = 1.0 if self.tau <= 0 else 1.0 - np.exp(-dt / self.tau)
        self.pos = self.pos + gain * (target - self.pos)


class _Capture:
    """A short queue of poses between the control thread and the camera thread; the oldest is dropped when full."""

    def __init__(self, depth: int = 3) -> None:
        self._cond = threading.Condition()
        self._items: collections.deque[tuple[int, float, np.ndarray]] = collections.deque()
        self._depth = depth
        self._stop = False
        self.dropped = 0

    def put(self, index: int, t: float, qpos: np.ndarray) -> None:
        with self._cond:
            if len(self._items) >= self._depth:
                self._items.popleft()
                self.dropped += 1
            self._items.append((index, t, qpos))
            self._cond.notify()

    def get(self) -> tuple[int, float, np.ndarray] | None:
        with self._cond:
            self._cond.wait_for(lambda: self._items or self._stop)
            return None if self._stop else self._items.popleft()

    def stop(self) -> None:
        with self._cond:
            self._stop = True
            self._cond.notify_all()


class SimBackend:
    """The simulated G1 behind the `RobotBackend` interface (see `omniclone.runtime.backend`)."""

    max_clock_slew = 3.0  # simulation time may run up to 4x slower than wall time when the CPU is starved

    def __init__(self, camera: str = "render", camera_hz: float = CAMERA_HZ, hand_time_constant_s: float = 0.1,
                 height: int = H.HEAD_CAMERA_HEIGHT, width: int = H.HEAD_CAMERA_WIDTH, camera_priority: int = 0,
                 camera_process: bool = True, capture_depth: int = 3, actuation: ActuationModel = MJLAB_ACTUATION,
                 scene: str = EMPTY_SCENE, scene_seed: int = 0) -> None:
        if camera not in CAMERA_MODES:
            raise ValueError(f"omniclone_g1 sim: camera must be one of {CAMERA_MODES}, got {camera!r}")
        self.scene = check_scene_name(scene, "sim back-end: scene")
        self.layout: TaskLayout | None = None if scene == EMPTY_SCENE else sample_layout(scene, scene_seed)
        self.camera_mode = camera
        self.actuation = actuation  # the controller's PD gains, torque limits, physics step and damping
        self.camera_priority = camera_priority  # SCHED_FIFO priority of the camera thread (0: normal)
        self.camera_process = camera_process  # render in a worker process (True) or in the camera thread
        self.camera_hz = camera_hz
        self.camera_shape = (height, width, 3)
        self.camera: FrameTimeline | None = None if camera == "none" else FrameTimeline()
        self.hands = FirstOrderHands(hand_time_constant_s)
        self.sim: G1Sim | None = None
        self._state_after_write: RobotState | None = None  # the sim's state after the last write, until it is read
        # held while the control loop steps or resets the sim, so other threads (a task's judge, a scripted operator
        # watching the cube) never read MuJoCo's data mid-step: its contact list is rebuilt inside every step
        self.step_lock = threading.Lock()
        self._movable = np.zeros(0, dtype=np.int64)  # the task scene's geoms that move between episodes
        self._capture_depth = capture_depth
        self._capture = _Capture(capture_depth)
        self._thread: threading.Thread | None = None
        self._next_capture = 0
        self._camera_error: BaseException | None = None
        self.render_seconds = 0.0
        self.render_pid: int | None = None  # the render worker process, while it runs
        self.frames = 0
        self.pelvis_height_min = float("inf")  # lowest pelvis height of the session (m)
        self.fall_times: list[float] = []  # sim time of every fall (`G1Sim.fallen`; re-armed once back up)
        self._down = False
        self.capture_times: list[float] = []  # robot-clock time of every capture, in order
        self.delivered: list[tuple[int, float]] = []  # (capture index, time) of every frame that reached `camera`

    # -- lifecycle --------------------------------------------------------------------------------

    def connect(self) -> None:
        self.sim = G1Sim(G1SimConfig(decimation=1, actuation=self.actuation, scene=self.scene))
        self._state_after_write = None
        self.sim.reset(layout=self.layout)
        self._movable = np.asarray(task_geom_ids(self.sim.model), dtype=np.int64)
        self._next_capture = 0
        if self.camera is not None:
            # One llvmpipe thread: on a small CPU, Mesa's default (one per core) steals the control
            # thread's core for every frame and is no faster under load (17 ms vs 22-35 ms here).
            os.environ.setdefault("LP_NUM_THREADS", "1")
            self._capture = _Capture(self._capture_depth)
            self.capture_times = []
            self.delivered = []
            ready = threading.Event()
            self._thread = threading.Thread(target=self._camera_loop, args=(ready,), name="omniclone-sim-camera", daemon=True)
            self._thread.start()
            ready.wait(timeout=90.0)
            if self._camera_error is not None:
                self.disconnect()
                raise RuntimeError(f"omniclone_g1 sim: the head camera failed to start ({self._camera_error}); "
                                   "camera=synthetic or camera=none run without rendering") from self._camera_error
            self._maybe_capture()  # the frame at t = 0

    def disconnect(self) -> None:
        self._capture.stop()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        if self.camera is not None:
            self.camera.close()
        if self.sim is not None:
            self.sim.close()
            self.sim = None

    # -- the control loop's calls ----------------------------------------------------------------

    def read_state(self) -> RobotState:
        state, self._state_after_write = self._state_after_write, None
        return state if state is not None else self.sim.state()

    def read_hands(self) -> np.ndarray:
        return self.sim.hand_closures() if self.sim.has_hands else self.hands.pos.copy()

    def write_targets(self, targets: Targets) -> None:
        # G1Sim is built with decimation 1, so each step is one physics step and a capture can fall
        # between the physics steps of a control period.
        physical = self.sim.has_hands
        hands = targets.hands if physical else None  # the fingers' setpoints hold for the period once written
        with self.step_lock:
            for _ in range(self.actuation.decimation):
                self.sim.step(targets.joints, targets.head, hands)
                hands = None
                self._maybe_capture()
            self._watch_for_falls()
            # the sim stands still until the next write: its state is read now, after the PD targets were handed
            # over, so the next tick's read (and its latency budget) is a hand-over, as on the robot's DDS state
            self._state_after_write = self.sim.state()
        if not physical:
            self.hands.step(targets.hands, POLICY_DT)

    def task_outcome(self) -> TaskOutcome | None:
        """The current episode scored by its task's success rule (None in the empty scene); safe from any thread."""
        if self.layout is None:
            return None
        with self.step_lock:
            return task_outcome(self.sim, self.layout)

    def object_position(self) -> np.ndarray:
        """The task cube's centre (world, m) between control periods; safe from any thread."""
        with self.step_lock:
            return self.sim.object_pose()[0]

    def _watch_for_falls(self) -> None:
        z = float(self.sim.data.qpos[2])
        self.pelvis_height_min = min(self.pelvis_height_min, z)
        if self._down:  # re-armed once the pelvis is back up
            self._down = z < FALL_HEIGHT_M
        elif self.sim.fallen():
            self.fall_times.append(self.sim.time)
            self._down = True

    def reset_pose(self, frame: ReferenceFrame | None = None, layout: TaskLayout | None = None) -> None:
        """Put the robot into `frame` (None: the default standing pose), at rest, one control period later; in a
        task scene the cube, furniture and target go to `layout` (None: the current episode's layout again)."""
        t = self.sim.time
        if layout is not None:
            if self.layout is None or layout.task != self.scene:
                raise ValueError(f"sim back-end: a {layout.task} layout does not fit the {self.scene} scene")
            self.layout = layout
        with self.step_lock:
            self.sim.reset(frame, head=frame.head_pos if frame is not None else None, layout=self.layout)
            self.sim.data.time = t + POLICY_DT
            self._state_after_write = None
        self.hands.pos = HAND_DEFAULT.copy() if frame is None or frame.hand_pos is None else np.asarray(frame.hand_pos, dtype=np.float64).copy()
        if self.camera is not None:
            if self.sim.time + 1e-9 < self._next_capture / self.camera_hz:  # the next capture is brought forward to now
                self._capture.put(self._next_capture, self.sim.time, self._pose())
                self.capture_times.append(self.sim.time)
                self._next_capture += 1
            else:
                self._maybe_capture()

    def stats(self) -> dict[str, Any]:
        return {
            "camera": self.camera_mode,
            "camera_frames": self.frames,
            "camera_dropped": self._capture.dropped,
            "camera_mean_render_ms": 1e3 * self.render_seconds / self.frames if self.frames else None,
            "camera_error": repr(self._camera_error) if self._camera_error else None,
            "pelvis_height_min_m": round(self.pelvis_height_min, 4) if self.pelvis_height_min != float("inf") else None,
            "falls": len(self.fall_times),  # G1Sim.fallen: pelvis low with a link other than the feet on the floor
            "fall_times_s": [round(t, 3) for t in self.fall_times],
        }

    # -- camera -------------------------------------------------------------------------------------

    def _maybe_capture(self) -> None:
        if self.camera is None:
            return
        t = self.sim.time
        if t + 1e-9 >= self._next_capture / self.camera_hz:
            self._capture.put(self._next_capture, t, self._pose())
            self.capture_times.append(t)
            self._next_capture += 1

    def _pose(self) -> np.ndarray:
        """What the camera thread renders: qpos and the task scene's movable geoms (`render_process.scene_pose`)."""
        return scene_pose(self.sim.model, self.sim.data, self._movable)

    def _camera_loop(self, ready: threading.Event) -> None:
        renderer = None
        raise_thread_priority(self.camera_priority, "camera")
        try:
            height, width, _ = self.camera_shape
            model = self.sim.model
            data = None
            if self.camera_mode == "render" and self.camera_process:
                renderer = RenderProcess(model, H.HEAD_CAMERA_NAME, height, width, configure=_normal_scheduling, movable_geoms=self._movable)
                self.render_pid = renderer.pid
            elif self.camera_mode == "render":
                data = mujoco.MjData(model)  # this thread's own: the control thread steps the sim's
                renderer = mujoco.Renderer(model, height, width)
            ready.set()
            while True:
                item = self._capture.get()
                if item is None:
                    return
                index, t, qpos = item
                start = time.perf_counter()
                if isinstance(renderer, RenderProcess):
                    image = renderer.render(qpos)
                elif renderer is not None:
                    data.qpos[:] = qpos[: model.nq]  # the model is this process's own: its movable geoms are already in place
                    mujoco.mj_kinematics(model, data)
                    mujoco.mj_comPos(model, data)
                    mujoco.mj_camlight(model, data)
                    renderer.update_scene(data, camera=H.HEAD_CAMERA_NAME)
                    image = renderer.render()
                else:
                    image = synthetic_frame(index, height, width)
                self.render_seconds += time.perf_counter() - start
                self.frames += 1
                self.camera.push(CameraFrame(t, image))
                self.delivered.append((index, t))
        except BaseException as exc:  # reported through stats() and by the robot's observation timeout
            self._camera_error = exc
            ready.set()
        finally:
            if renderer is not None:
                renderer.close()
            self.render_pid = None


def _normal_scheduling(pid: int) -> None:
    """Normal (SCHED_OTHER) scheduling for the render worker, which would inherit the camera thread's real-time priority."""
    if hasattr(os, "sched_setscheduler"):
        os.sched_setscheduler(pid, os.SCHED_OTHER, os.sched_param(0))


def from_config(config: Any, actuation: ActuationModel = MJLAB_ACTUATION) -> SimBackend:
    """The sim back-end a robot config asks for (`camera`, `camera_fps`, `hand_time_constant_s`, ...; absent fields: no camera)."""
    # The camera thread runs just below the control thread: a robot's camera outranks other programs.
    return SimBackend(camera=getattr(config, "camera", "none"), camera_hz=getattr(config, "camera_fps", CAMERA_HZ),
                      hand_time_constant_s=getattr(config, "hand_time_constant_s", 0.1),
                      camera_priority=max(0, getattr(config, "control_thread_priority", 0) - 1),
                      camera_process=getattr(config, "camera_process", True),
                      capture_depth=16 if getattr(config, "sim_clock", "wall") == "lockstep" else 3,  # lock-step waits for frames, never drops them
                      actuation=actuation, scene=getattr(config, "scene", EMPTY_SCENE), scene_seed=getattr(config, "scene_seed", 0))
