"""`--robot.type=omniclone_g1`: the Unitree G1 with OmniClone's tracker as its low-level controller."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.robots.config import RobotConfig

from omniclone.embodiment.timing import CAMERA_HZ
from omniclone.unitree.config import UnitreeBackendConfig

ROBOT_TYPE = "omniclone_g1"
CONTROLLER_FLAGS = "omniclone_g1: robot."  # how controller errors name --robot.controller / --robot.checkpoint (`controller.spec`)
EPISODE_RESETS: tuple[str, ...] = ("stand", "reference", "none")


@RobotConfig.register_subclass(ROBOT_TYPE)
@dataclass
class OmniCloneG1Config(RobotConfig):
    # Where the robot is: "sim" (MuJoCo, embedded default) or "unitree" (a real G1 over DDS, or
    # `omniclone sim-bridge` on the loopback interface).
    backend: str = "sim"
    # The unitree back-end's settings (--robot.unitree.interface=eth0, --robot.unitree.startup_s=3, ...).
    unitree: UnitreeBackendConfig = field(default_factory=UnitreeBackendConfig)
    # Sim back-end scene (omniclone.embodiment.task_layout): "empty" (the floor) or a task scene, "pick_place"
    # (a table with a cube and a target zone) or "squat_pick_place" (the cube on a low shelf). Task scenes
    # give the hands physical fingers; the cube and target are re-drawn for every episode from scene_seed +
    # the episode's number in this session, and each episode's row in meta/episodes gets the task's
    # success flag and reasons (task_success, task_failure, task_seed, ...).
    scene: str = "empty"
    scene_seed: int = 0
    # Low-level controller, a policy spec (omniclone.controller.spec): "default" (OmniClone's shipped
    # tracker), "tracker:FILE.onnx", "twist2:FILE.onnx[?drift=G]", "replay" (reference joints as PD
    # targets, no balance), "hold", "module:package.module:Class"; aliases "auto"/"tracker" (the shipped
    # tracker or `checkpoint`) and "joint_replay". The robot's PD follows the controller's actuation model.
    controller: str = "auto"
    # Exported tracker (.onnx) to load instead of the shipped one (needs controller=auto|tracker).
    checkpoint: str | None = None
    # Head camera of the sim back-end: "render" (MuJoCo, 480x640), "synthetic" (frames encoding their
    # capture time, for synchronisation checks) or "none".
    camera: str = "render"
    camera_fps: float = CAMERA_HZ
    # Render the sim head camera in a worker process of its own (default), so rendering never holds
    # this process's GIL and delays the control thread; false renders in a thread of this process.
    camera_process: bool = True
    # Sim back-end clock. "wall" (default): the 50 Hz loop runs in real time like a real robot, so a live
    # operator sees a real-time robot; a starved CPU can then record fewer rows than the episode's
    # length. "lockstep": simulated time advances exactly one tick per recorded frame (the loop waits
    # for the recorder), so every episode is complete whatever the load — for generating datasets.
    sim_clock: str = "wall"
    # Sim back-end, at the start of every episode after the first (after each save or re-record):
    # "stand" (default) resets the robot to the default standing pose where it is, heading kept (in a task
    # scene: at the scene's origin facing the table, where the layout expects it);
    # "reference" to the teleoperator's current command (joints, pelvis orientation, head, hands);
    # "none" keeps the previous episode's end state (a fall stays a fall). Ignored by the unitree back-end.
    episode_reset: str = "stand"
    # Seconds without a new action before the robot moves to the safe hold (default standing pose).
    command_timeout_s: float = 0.25
    # Seconds over which the reference moves into the hold, and back to the commands when they resume.
    hold_blend_s: float = 1.0
    engage_blend_s: float = 1.0
    # Simulated Inspire hands: first-order response time constant (the MJCF has no hands).
    hand_time_constant_s: float = 0.1
    # get_observation() waits at most this long for the next synchronised sample.
    observation_timeout_s: float = 2.0
    # Synchronised samples a slow caller may fall behind before the oldest are dropped.
    max_observation_backlog: int = 25
    # Free disk space required at the dataset root before recording starts (MB).
    min_free_disk_mb: int = 1024
    # Real-time (SCHED_FIFO) priority of the 50 Hz control thread (the sim camera's is one less) when
    # the OS allows it; > 0 also makes Python hand the GIL over within 1 ms. 0 = normal scheduling.
    control_thread_priority: int = 10
    # With --display_data=true (rerun): also log the tracking error per joint group and lay out the head
    # camera, the tracking error and one state-vs-command plot per joint group (omniclone.collect.display).
    display_views: bool = True
    # Write the control-loop and camera statistics here as JSON at disconnect (optional).
    stats_path: str | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        from omniclone.controller.spec import resolve_controller_spec
        from omniclone.collect.errors import RecordingConfigError

        try:
            resolve_controller_spec(self.controller, self.checkpoint, where=CONTROLLER_FLAGS)
        except ValueError as exc:
            raise RecordingConfigError(str(exc)) from None
        from omniclone.embodiment.task_layout import EMPTY_SCENE, check_scene_name

        try:
            check_scene_name(self.scene, "robot.scene")
        except ValueError as exc:
            raise RecordingConfigError(str(exc)) from None
        if self.scene != EMPTY_SCENE and self.backend != "sim":
            raise RecordingConfigError(f"robot.scene={self.scene} needs the sim back-end (robot.backend={self.backend!r} is a real robot)")
        if self.sim_clock not in ("wall", "lockstep"):
            raise RecordingConfigError(f"robot.sim_clock must be wall or lockstep, got {self.sim_clock!r}")
        if self.episode_reset not in EPISODE_RESETS:
            raise RecordingConfigError(f"robot.episode_reset must be one of {EPISODE_RESETS}, got {self.episode_reset!r}")
        for name in ("command_timeout_s", "observation_timeout_s", "camera_fps"):
            if not getattr(self, name) > 0:
                raise RecordingConfigError(f"robot.{name} must be positive, got {getattr(self, name)}")
        for name in ("hold_blend_s", "engage_blend_s", "hand_time_constant_s"):
            if getattr(self, name) < 0:
                raise RecordingConfigError(f"robot.{name} must be >= 0, got {getattr(self, name)}")
