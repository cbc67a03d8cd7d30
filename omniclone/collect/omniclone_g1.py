"""`OmniCloneG1`: LeRobot's `Robot` interface on the G1 whose low-level controller is OmniClone's tracker.

An action is a whole-body command (the tracker's reference, `layout.ACTION_NAMES`); a background
thread runs the controller at 50 Hz and writes PD targets whatever rate the caller uses
(`control_loop`). `get_observation()` returns the synchronised samples of consecutive 50 Hz ticks:
the state of that tick and the head image interpolated at its instant (`interpolation`).
"""

from __future__ import annotations

import json
import logging
import sys
import time
from functools import cached_property
from pathlib import Path
from typing import Any, Callable

import numpy as np
from lerobot.robots.robot import Robot

from omniclone.collect import durable
from omniclone.runtime.backend import BackendError, make_backend
from omniclone.collect.command_buffer import CommandBuffer, HoldPolicy
from omniclone.collect.config_omniclone_g1 import CONTROLLER_FLAGS, ROBOT_TYPE, OmniCloneG1Config
from omniclone.collect.control_loop import ControlLoop, SampleQueue, TickSample
from omniclone.collect.display import RecordView
from omniclone.collect.errors import RecordingConfigError
from omniclone.collect.frame_sources import live_source
from omniclone.collect.layout import ACTION_NAMES, CAMERA_KEY, STATE_NAMES, parse_action, state_vector
from omniclone.controller.spec import make_controller
from omniclone.runtime.safety import TargetLimits
from omniclone.embodiment import head as H
from omniclone.embodiment.actuation import actuation_of
from omniclone.motion.frame import ReferenceFrame

logger = logging.getLogger(__name__)


class RobotNotConnectedError(RuntimeError):
    pass


class HeadCamera:
    """The robot's head camera as LeRobot scripts see it in `robot.cameras` (frames come from the back-end)."""

    def __init__(self, fps: float, height: int, width: int) -> None:
        self.fps = fps
        self.height = height
        self.width = width


def episode_start_pose(mode: str, state, command, at_origin: bool = False) -> ReferenceFrame:
    """Where an episode starts (`episode_reset`): standing where the robot is, heading kept (`at_origin`: standing at
    the scene's origin facing +x, where a task scene's layout expects the robot), or the command's pose."""
    from omniclone import rotations as rot
    from omniclone.collect.replay import standing_root_height
    from omniclone.embodiment import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT

    x, y = float(state.root_pos[0]), float(state.root_pos[1])
    z3, z29 = np.zeros(3), np.zeros(29)
    if mode == "reference" and command is not None:
        quat = rot.quat_normalize(np.asarray(command.waist_quat, dtype=np.float64))
        joints = np.asarray(command.joint_pos, dtype=np.float64)
        return ReferenceFrame(0.0, np.array([x, y, standing_root_height(joints, quat)]), quat, joints.copy(), z29, z3, z3,
                              head_pos=np.asarray(command.head_pos, dtype=np.float64).copy(),
                              hand_pos=np.asarray(command.hand_pos, dtype=np.float64).copy())
    if at_origin:
        return ReferenceFrame(0.0, np.array([0.0, 0.0, DEFAULT_ROOT_HEIGHT]), np.array([1.0, 0.0, 0.0, 0.0]), DEFAULT_JOINT_POS.copy(), z29, z3, z3)
    quat = rot.quat_yaw_only(np.asarray(state.root_quat, dtype=np.float64))
    return ReferenceFrame(0.0, np.array([x, y, DEFAULT_ROOT_HEIGHT]), quat, DEFAULT_JOINT_POS.copy(), z29, z3, z3)


def _check_setup(config: OmniCloneG1Config) -> None:
    """The back-end exists and can deliver what the config asks of it (RecordingConfigError otherwise)."""
    from omniclone.runtime.backend import BACKENDS
    from omniclone.runtime.sim_backend import CAMERA_MODES

    if config.backend not in BACKENDS:
        raise RecordingConfigError(f"robot.backend={config.backend!r}: expected one of {', '.join(sorted(BACKENDS))}")
    if config.camera not in CAMERA_MODES:
        raise RecordingConfigError(f"robot.camera={config.camera!r}: expected one of {', '.join(CAMERA_MODES)}")
    if config.backend == "unitree" and config.camera != "none":
        raise RecordingConfigError(
            f"robot.backend=unitree delivers no head image for robot.camera={config.camera!r} (render and synthetic are "
            "the simulator's cameras): pass --robot.camera=none"
        )
    if config.checkpoint is not None and not Path(config.checkpoint).is_file():
        raise RecordingConfigError(f"robot.checkpoint={config.checkpoint}: no such file (an exported tracker .onnx)")


class OmniCloneG1(Robot):
    config_class = OmniCloneG1Config
    name = ROBOT_TYPE

    def __init__(self, config: OmniCloneG1Config) -> None:
        """Checks the back-end, camera and controller settings and loads the controller now, so a bad setting
        fails (in one line, `errors`) before `lerobot-record` creates the dataset."""
        super().__init__(config)
        self.config = config
        _check_setup(config)
        try:
            self.controller_name, self._controller = make_controller(config.controller, config.checkpoint, where=CONTROLLER_FLAGS)
        except (ValueError, OSError) as exc:
            raise RecordingConfigError(str(exc)) from None
        durable.set_min_free_mb(config.min_free_disk_mb)  # for the dataset the record entry point creates (durable.install)
        self.cameras = {} if config.camera == "none" else {CAMERA_KEY: HeadCamera(config.camera_fps, H.HEAD_CAMERA_HEIGHT, H.HEAD_CAMERA_WIDTH)}
        self.display = RecordView(with_camera=bool(self.cameras)) if config.display_views else None
        self.backend = None
        self.loop: ControlLoop | None = None
        self.commands: CommandBuffer | None = None
        self.samples: SampleQueue | None = None
        self._t0 = 0.0
        self.episode = 0  # episodes begun in this session (the task layout's seed offset)
        self.task_outcomes: list[dict[str, Any]] = []  # the task scene's episode-row fields of every saved episode
        # Where each episode begins, for a caller that scripts them (`omniclone task record`: its operator's first frame for
        # the episode's layout, which it may plan meanwhile); None: the pose `episode_reset` names.
        self.episode_start: Callable[[Any], ReferenceFrame] | None = None

    # -- features -------------------------------------------------------------------------------------

    @cached_property
    def observation_features(self) -> dict[str, type | tuple]:
        features: dict[str, type | tuple] = dict.fromkeys(STATE_NAMES, float)
        if self.cameras:
            features[CAMERA_KEY] = (H.HEAD_CAMERA_HEIGHT, H.HEAD_CAMERA_WIDTH, 3)
        return features

    @cached_property
    def action_features(self) -> dict[str, type]:
        return dict.fromkeys(ACTION_NAMES, float)

    # -- lifecycle ------------------------------------------------------------------------------------

    @property
    def is_connected(self) -> bool:
        return self.loop is not None and self.loop.running

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        pass  # nothing to calibrate: joint offsets are the robot's own (sim) or its firmware's

    def configure(self) -> None:
        pass

    def connect(self, calibrate: bool = True) -> None:
        if self.is_connected:
            raise RuntimeError(f"{self} is already connected")
        cfg = self.config
        controller = self._controller
        if cfg.control_thread_priority > 0:
            # Hand the GIL over within 1 ms (Python's default is 5 ms) so the 50 Hz thread is never held up long.
            sys.setswitchinterval(0.001)
        self.backend = make_backend(cfg, actuation_of(controller))
        self.backend.connect()
        self.commands = CommandBuffer(HoldPolicy(cfg.command_timeout_s, cfg.hold_blend_s, cfg.engage_blend_s))
        lockstep = self.lockstep
        self.samples = SampleQueue(max_backlog=cfg.max_observation_backlog, lockstep=lockstep)
        stream = live_source()  # lerobot-record with omniclone_teleop in this process: follow its stream or clip, with look-ahead
        self.loop = ControlLoop(
            self.backend, controller, self.commands, TargetLimits(actuation=actuation_of(controller)), self.samples, realtime=True, priority=cfg.control_thread_priority,
            lockstep=lockstep, follow=stream.follow(cfg.engage_blend_s) if stream is not None else None,
        )
        self._t0 = time.perf_counter()
        self.loop.start()
        if self.layout is not None:
            durable.EPISODE_FIELD_PROVIDERS.append(self.episode_fields)
        if cfg.episode_reset != "none" and hasattr(self.backend, "reset_pose"):
            durable.EPISODE_LISTENERS.append(self.reset_episode)
            if not durable.installed():
                logger.warning("%s: crash-safe recording is not installed, so episodes will not reset (episode_reset=%s): "
                               "import lerobot_robot_omniclone or call omniclone.collect.durable.install() before creating the "
                               "dataset", self, cfg.episode_reset)
        logger.info("%s connected: backend=%s controller=%s camera=%s", self, cfg.backend, self.controller_name, cfg.camera)

    @property
    def lockstep(self) -> bool:
        """Simulated time advances one tick per observation taken (`sim_clock=lockstep`, sim back-end only)."""
        return self.config.sim_clock == "lockstep" and self.config.backend == "sim"

    @property
    def layout(self):
        """The current episode's task layout (`embodiment.task_layout.TaskLayout`; None in the empty scene or before connect)."""
        return getattr(self.backend, "layout", None)

    def task_outcome(self):
        """The current episode scored by its task's success rule now (`sim.task_success.TaskOutcome`; None without a task)."""
        return None if self.layout is None else self.backend.task_outcome()

    def episode_fields(self) -> dict[str, Any]:
        """The columns a task scene adds to the episode's row of meta/episodes as it is saved (`durable`)."""
        outcome, layout = self.task_outcome(), self.layout
        fields = {"task_name": layout.task, "task_seed": layout.seed, **outcome.episode_fields()}
        self.task_outcomes.append(fields)
        return fields

    def reset_episode(self, next_layout: bool = True) -> None:
        """Reset the simulated robot for a new episode (`episode_reset`, or `episode_start` where a caller set it): the next
        observation is of the new pose, and in a task scene the next layout (seed `scene_seed` + episode number; the
        current one again with `next_layout=False`, the first episode's start).

        Called by the dataset after each saved or re-recorded episode; a no-op on back-ends that cannot teleport."""
        mode = self.config.episode_reset
        if self.loop is None or mode == "none" or not hasattr(self.backend, "reset_pose"):
            return
        layout = None
        if self.layout is not None and next_layout:
            from omniclone.embodiment.task_layout import sample_layout

            self.episode += 1
            layout = sample_layout(self.config.scene, self.config.scene_seed + self.episode)
        if self.episode_start is not None:
            start = self.episode_start(layout if layout is not None else self.layout)
            make_frame = lambda state, command: start  # noqa: E731
        else:
            at_origin = self.layout is not None and mode == "stand"
            make_frame = lambda state, command: episode_start_pose(mode, state, command, at_origin)  # noqa: E731
        if not self.loop.request_reset(make_frame, layout=layout):
            logger.warning("%s: the episode reset did not happen (control loop not running)", self)

    def disconnect(self) -> None:
        if self.loop is None:
            return
        if self.reset_episode in durable.EPISODE_LISTENERS:
            durable.EPISODE_LISTENERS.remove(self.reset_episode)
        if self.episode_fields in durable.EPISODE_FIELD_PROVIDERS:
            durable.EPISODE_FIELD_PROVIDERS.remove(self.episode_fields)
        self.loop.stop()
        stats = self.stats()
        self.backend.disconnect()
        self.loop = None
        logger.info("%s disconnected: %s", self, json.dumps(stats))
        if self.config.stats_path:
            path = Path(self.config.stats_path)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(stats, indent=2))

    def stats(self) -> dict[str, Any]:
        """Control-loop, observation and back-end counters (also logged at disconnect)."""
        loop = self.loop
        out: dict[str, Any] = {"controller": self.controller_name, "backend": self.config.backend}
        if loop is not None:
            out.update(loop.stats.summary())
            wall = time.perf_counter() - self._t0
            out["wall_s"] = wall
            out["slewed_ticks"] = loop.slewed_ticks
            out["episode_resets"] = loop.resets
            out["sim_clock"] = "lockstep" if loop.lockstep else "wall"
            out["realtime_priority"] = loop.priority_set
            out["fault"] = repr(loop.fault) if loop.fault else None
        if self.samples is not None:
            out.update(
                observations=self.samples.returned,
                observation_drops=self.samples.dropped,
                observation_restarts=self.samples.restarts,
                observations_skipped_after_pauses=self.samples.skipped,
            )
        if self.commands is not None:
            out.update(commands_received=self.commands.received, safe_holds=self.commands.holds)
        if self.backend is not None:
            out.update(self.backend.stats())
        if self.config.scene != "empty":
            out.update(scene=self.config.scene, task_episodes=len(self.task_outcomes),
                       task_successes=sum(bool(f["task_success"]) for f in self.task_outcomes))
        return out

    # -- I/O ------------------------------------------------------------------------------------------

    def _require_connected(self) -> None:
        if self.loop is None:
            raise RobotNotConnectedError(f"{self} is not connected; call connect() first")
        if self.loop.fault is not None:
            raise RuntimeError(f"{self}: the control loop stopped after repeated errors: {self.loop.fault!r}")
        fault = getattr(self.backend, "fault", None)
        if fault:  # a real robot in damping: no further sample is a demonstration; stop recording
            raise BackendError(
                f"{self}: the robot faulted and is damping ({fault}); the episode in progress is discarded "
                "(only episodes saved before it are in the dataset) and recording stops"
            )

    def _next_sample(self) -> tuple[TickSample, np.ndarray | None]:
        cam = self.backend.camera
        timeout = self.config.observation_timeout_s
        sample = self.samples.next(timeout, (lambda: cam.latest_time) if cam is not None else (lambda: None))
        if sample is None:
            self._require_connected()
            raise TimeoutError(f"{self}: no control tick within {timeout} s")
        if cam is None:
            return sample, None
        image = cam.image_at(sample.time, timeout)
        if image is None:
            raise TimeoutError(
                f"{self}: no head-camera frame after t={sample.time:.3f} s within {timeout} s ({self.backend.stats()})"
            )
        return sample, image

    def get_observation(self) -> dict[str, Any]:
        """The next 50 Hz tick: its state (`STATE_NAMES`) and, with a camera, the head image at its instant."""
        self._require_connected()
        sample, image = self._next_sample()
        s = sample.state
        head = s.head_pos if s.head_pos is not None else H.HEAD_DEFAULT
        values = state_vector(s.joint_pos, sample.hands, s.imu_quat, head)
        obs: dict[str, Any] = dict(zip(STATE_NAMES, values.tolist(), strict=True))
        if self.display is not None:  # rerun views of --display_data=true (a no-op without it)
            self.display.log_tick(values, sample.command.to_vector(), self.commands.received > 0)
        if image is not None:
            obs[CAMERA_KEY] = image
        return obs

    def send_action(self, action: dict[str, Any]) -> dict[str, Any]:
        """Make `action` (a whole-body command, `ACTION_NAMES`) the command from the next tick on.

        Raises `layout.ActionError` for malformed actions (the robot keeps its last good command).
        Returns the command as the robot will track it.
        """
        self._require_connected()
        command = parse_action(action)
        self.commands.push(command, self._robot_clock())
        return command.to_dict()

    def _robot_clock(self) -> float:
        """The robot clock at the latest tick (commands are stamped with it; they apply from the next tick)."""
        t = self.loop.last_tick_time if self.loop is not None else None
        return 0.0 if t is None else t
