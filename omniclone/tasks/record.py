"""`omniclone task record`: scripted pick-and-place demonstrations through the real teleop path into a LeRobot dataset.

    operator thread: ScriptedOperator (plan of this episode's layout, wrist feedback from the robot) -> Sender
        --UDP--> OmniCloneTeleop(source=udp): receiver, FIFO -> omniclone_g1 (scene=TASK, lock-step sim)
    LeRobot record_loop: teleop.get_action() -> robot.send_action(); robot.get_observation() -> dataset

The operator sends one frame per robot tick: in lock-step simulated time advances one tick per recorded
row, so the plan's timeline stays on the robot's whatever the CPU load. An episode ends when the robot has
run the whole plan and its settling time (the operator ends LeRobot's loop early, as the keyboard's right
arrow does), not after a wall-clock time: a starved loop records fewer rows per second, never a shorter task. Like a person at the controls it
watches the robot's right hand and the cube (the sim's state) and corrects its own hand. Each saved episode's row of
meta/episodes carries the task's success and reasons (`OmniCloneG1.episode_fields`).

Each episode begins where its operator's plan begins, as `tasks.episode` begins its own: the robot's episode
reset (`OmniCloneG1.episode_start`) plans the next layout's episode and puts the robot into its first frame,
frames sent before the reset are dropped, and the episode's first tick waits for that frame. A robot reset to
standing instead, off the plan's slightly crouched, balanced start, tracked the plan several centimetres off
and succeeded at 28 of 40 pick_place seeds where the plan's start gave 39 (docs/tasks.md).
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from omniclone.embodiment.bodies import HAND_INDICES
from omniclone.embodiment.task_layout import TASK_NAMES, TaskLayout
from omniclone.embodiment.timing import POLICY_HZ
from omniclone.motion.frame import ReferenceFrame
from omniclone.tasks.operator import ScriptedOperator, operator_for
from omniclone.tasks.plan import RIGHT

SETTLE_S: float = 0.5  # recorded after the plan ends, so the released cube comes to rest before the episode is scored
WALL_TIME_LIMIT: float = 6.0  # x the episode's simulated length: record_loop's own limit, in case the robot stalls
FIRST_FRAME_TIMEOUT_S: float = 5.0
STALE_TIMEOUT_S: float = 10.0
POLL_S: float = 0.002


class TaskRecordError(RuntimeError):
    pass


@dataclass
class RecordSettings:
    task: str
    root: Path
    episodes: int = 20
    seed: int = 0
    controller: str = "default"
    camera: str = "render"
    repo_id: str = "omniclone/task"


class OperatorStream:
    """The operator thread: for the current episode's layout, a plan realised frame by frame and sent over UDP, one frame per robot tick."""

    def __init__(self, robot, sender) -> None:
        self.robot = robot
        self.sender = sender
        self._end_k: int | None = None  # the episode's rows: its ticks up to SETTLE_S after the operator's last frame
        self._rows0 = 0  # the robot's observations taken before the episode began
        self.operator: ScriptedOperator | None = None
        self._episode_t0: float | None = None
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._planned: ScriptedOperator | None = None  # the latest episode's operator (its IK solvers are reused)
        self._pending: tuple[ScriptedOperator, ReferenceFrame] | None = None  # the planned episode and its first frame
        self._last_k = -1
        self._stale = None  # the robot's state object when the episode began (the last tick before its reset)
        self.sent = 0
        self.error: BaseException | None = None

    def plan_episode(self, layout: TaskLayout) -> ReferenceFrame:
        """The robot's `episode_start`: plan the episode of `layout` (IK realisation, ~2 s) and return its first frame,
        where the robot is put; `begin` then starts the stream there. Meanwhile the last episode's operator is stopped,
        so nothing it sends reaches the new episode."""
        with self._lock:
            self.operator = None
        operator = self._planned = operator_for(layout, self._planned)
        self._pending = (operator, operator.frame(0))
        return self._pending[1]

    def begin(self) -> ScriptedOperator:
        """Start the planned episode on the reset robot: its first frame is sent and the operator watches the ticks that follow."""
        if self._pending is None:
            raise TaskRecordError("the robot did not reset for the next episode: no episode was planned")
        (operator, first), self._pending = self._pending, None
        with self._lock:
            self.operator = operator
            self._end_k = None
            self._rows0 = self.robot.samples.returned
            self._episode_t0 = None
            self._last_k = -1
            self._stale = getattr(self.robot.loop, "latest_state", None)  # the last tick before the reset
        self._send(first)
        return operator

    def episode_recorded(self) -> bool:
        """Whether the recorder has taken every row of the episode: each tick up to SETTLE_S after the operator's last frame."""
        end = self._end_k
        return end is not None and self.robot.samples.returned - self._rows0 >= end

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="omniclone-task-operator", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def _cube(self) -> np.ndarray:
        """Where the operator sees the cube: the simulated scene's cube (read between the control thread's steps)."""
        return self.robot.backend.object_position()

    def _send(self, frame) -> None:
        now = time.monotonic_ns()
        self.sender.send(frame, now, now)
        self.sent += 1

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                state = getattr(self.robot.loop, "latest_state", None) if self.robot.loop is not None else None
                with self._lock:
                    op = self.operator
                    if op is not None and state is not None and state is not self._stale:
                        if self._episode_t0 is None:
                            self._episode_t0 = state.time
                        k = int(round((state.time - self._episode_t0) * POLICY_HZ))
                        if k > self._last_k:
                            self._last_k = k
                            # The robot tracks what the FIFO released a period after sending: the frame before the last one sent.
                            op.observe(k, state.body_pos[HAND_INDICES[RIGHT]], state.body_quat[HAND_INDICES[RIGHT]], self._cube())
                            self._send(op.frame(k + 1))
                            if self._end_k is None and op.done:
                                self._end_k = k + 1 + int(round(SETTLE_S * POLICY_HZ))
                time.sleep(POLL_S)
        except BaseException as exc:  # reported by record_task
            self.error = exc


class EpisodeEvents(dict):
    """LeRobot's record-loop events, where `exit_early` also holds once the recorder has taken the episode's last row.

    The record loop reads the flag before it takes each observation, so an episode is exactly its ticks: an
    operator thread setting the flag would race the recorder, which runs up to `LOCKSTEP_AHEAD` ticks behind
    the lock-step robot or catches up on it."""

    def __init__(self, stream: OperatorStream) -> None:
        super().__init__(exit_early=False, stop_recording=False, rerecord_episode=False)
        self.stream = stream

    def __getitem__(self, key: str):
        return True if key == "exit_early" and self.stream.episode_recorded() else super().__getitem__(key)


def record_task(settings: RecordSettings, progress: Callable[[int, int, dict], None] | None = None) -> dict:
    """Record `settings.episodes` scripted episodes of `settings.task` into `settings.root`; returns the summary figures."""
    from lerobot.configs.video import RGBEncoderConfig
    from lerobot.datasets import LeRobotDataset
    from lerobot.processor import make_default_processors
    from lerobot.scripts.lerobot_record import record_loop
    from lerobot.utils.feature_utils import hw_to_dataset_features

    from omniclone.collect import OmniCloneG1, OmniCloneG1Config, OmniCloneTeleop, OmniCloneTeleopConfig, durable
    from omniclone.collect.validate import validate_dataset
    from omniclone.teleop import udp_frame_source  # noqa: F401  (registers frame source "udp")
    from omniclone.teleop.sender import Sender

    if settings.task not in TASK_NAMES:
        raise TaskRecordError(f"unknown task {settings.task!r}; expected one of {', '.join(TASK_NAMES)}")
    if settings.episodes < 1:
        raise TaskRecordError(f"--episodes must be at least 1, got {settings.episodes}")
    root = Path(settings.root)
    if root.exists():
        raise TaskRecordError(f"{root} already exists: choose a new --root (a dataset is never overwritten)")
    # The operator sends one frame per robot tick and the lock-step robot's clock pauses while the recorder saves or
    # the CPU is starved: a pause is not a lost operator, so the stream goes stale only after STALE_TIMEOUT_S.
    # On loopback there is no jitter for the FIFO to absorb: a one-frame FIFO releases each frame at the next tick (the
    # operator closes its loop through the robot, and every tick of delay costs it: docs/tasks.md).
    teleop = OmniCloneTeleop(OmniCloneTeleopConfig(source="udp", listen="127.0.0.1:0", buffer=1, first_frame_timeout_s=0,
                                                   stale_timeout_s=STALE_TIMEOUT_S))
    robot = OmniCloneG1(OmniCloneG1Config(scene=settings.task, scene_seed=settings.seed, controller=settings.controller,
                                          camera=settings.camera, sim_clock="lockstep", episode_reset="stand"))
    features = {**hw_to_dataset_features(robot.action_features, "action"),
                **hw_to_dataset_features(robot.observation_features, "observation")}
    durable.install()  # crash-safe episodes, the robot's episode resets and the task's episode fields
    dataset = None
    sender = None
    stream = None
    episodes: list[dict] = []
    started = time.perf_counter()
    teleop.connect()
    try:
        sender = Sender(("127.0.0.1", teleop.source.receiver.address[1]))
        robot.connect()
        stream = OperatorStream(robot, sender)
        events = EpisodeEvents(stream)
        stream.start()  # the operator thread: it sends nothing until an episode begins
        robot.episode_start = stream.plan_episode  # every episode starts where its operator's plan does
        robot.reset_episode(next_layout=False)
        operator = stream.begin()
        if not teleop.wait_for_first_frame(FIRST_FRAME_TIMEOUT_S):
            raise TaskRecordError(f"no operator frame reached the teleop receiver within {FIRST_FRAME_TIMEOUT_S:g} s")
        dataset = LeRobotDataset.create(settings.repo_id, int(POLICY_HZ), features, root=root, robot_type=robot.name,
                                        streaming_encoding=True, encoder_threads=1,
                                        rgb_encoder=RGBEncoderConfig(vcodec="h264", preset="ultrafast"))
        processors = make_default_processors()
        for e in range(settings.episodes):
            if e > 0:
                operator = stream.begin()  # saving the last episode reset the robot to the next layout's start (`plan_episode`)
            layout = robot.layout
            seconds = WALL_TIME_LIMIT * (operator.max_frames / POLICY_HZ + SETTLE_S)
            events["exit_early"] = False
            record_loop(robot=robot, events=events, fps=int(POLICY_HZ), teleop_action_processor=processors[0],
                        robot_action_processor=processors[1], robot_observation_processor=processors[2], dataset=dataset,
                        teleop=teleop, control_time_s=seconds, single_task=layout.task_string)
            if stream.error is not None:
                raise TaskRecordError(f"the scripted operator failed: {stream.error!r}") from stream.error
            dataset.save_episode()
            fields = dict(robot.task_outcomes[-1])
            fields["operator_waited_frames"] = dict(operator.waited)  # held at its gates (tasks.operator.GATES)
            fields["operator_regrasps"] = operator.regrasps  # grasps tried again (tasks.operator.MAX_REGRASPS)
            fields["operator_regrasp_frames"] = operator.regrasp_frames
            episodes.append(fields)
            if progress:
                progress(e + 1, settings.episodes, fields)
    finally:
        if stream is not None:
            stream.stop()
        if dataset is not None:
            dataset.finalize()
        robot_stats = robot.stats() if robot.is_connected else {}
        if robot.is_connected:
            robot.disconnect()
        if sender is not None:
            sender.close()
        teleop.disconnect()
    check = validate_dataset(root)
    if not check.ok:
        raise TaskRecordError(f"{root}: the recorded dataset does not validate: {'; '.join(check.errors[:5])}")
    successes = sum(bool(f["task_success"]) for f in episodes)
    summary = {
        "task": settings.task,
        "root": str(root),
        "episodes": len(episodes),
        "successes": successes,
        "success_rate": successes / len(episodes),
        "seeds": [f["task_seed"] for f in episodes],
        "failures": {str(f["task_seed"]): f["task_failure"] for f in episodes if not f["task_success"]},
        "frames": check.frames,
        "controller": settings.controller,
        "wall_s": time.perf_counter() - started,
        "robot": {k: robot_stats.get(k) for k in ("controller", "ticks", "deadline_misses", "falls", "camera_frames", "camera_dropped")},
        "per_episode": episodes,
    }
    (root / "meta" / "omniclone_task_summary.json").write_text(json.dumps(summary, indent=2, default=_jsonable))
    return summary


def _jsonable(value):
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
