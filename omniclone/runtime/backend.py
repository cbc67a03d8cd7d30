"""Robot back-ends: what every 50 Hz loop (`teleop serve`, `omniclone_g1`, `vla-serve`) needs from a G1, simulated or real.

A back-end is a class with this interface (`RobotBackend`); the loop kernel (`runtime.loop`) calls it from its own
thread, one tick every 20 ms, in this order: `read_state`, `read_hands`, then `write_targets`.

- `connect()`: bring the robot up (open the transport, start the head camera). After it returns,
  `read_state()` is valid. Hardware back-ends do their start-up sequence (e.g. moving smoothly to the
  default pose) here or report that they are not ready by raising `BackendError`.
- `disconnect()`: stop the camera and release everything; hardware goes to a safe state (damping).
  Called once, after the control loop has stopped.
- `read_state() -> RobotState`: the robot now. `state.time` is on the **robot clock** (seconds,
  monotonic: simulation time for `sim`, time since connect for hardware); `head_pos` is set.
- `read_hands() -> np.ndarray`: the 12 hand joint states (closure fractions, `embodiment.hands` order).
- `write_targets(targets: Targets)`: PD position targets for the coming control period (29 joints,
  2 head joints, 12 hand joints), already inside the joint and torque limits. The simulated back-end
  advances its physics by one period here; a hardware back-end sends them and returns at once.
- `camera: FrameTimeline | None`: where the back-end pushes head-camera frames, each stamped with
  its capture time on the robot clock (`runtime.camera.CameraFrame`); None without a camera.
- `camera_shape: tuple[int, int, int]`: (height, width, 3) of those frames.
- `stats() -> dict`: counters worth reporting (frames captured/dropped, transport errors, ...).
- optional `fault: str | None`: set (to the reason) once the robot faulted and is damping for good;
  `omniclone_g1` then refuses every further observation and action (`BackendError`), so
  `lerobot-record` discards the episode in progress and stops with a non-zero exit.
- optional `reset_pose(frame)`: teleport the robot into a pose between two ticks (the sim back-end;
  `omniclone_g1`'s `episode_reset`).
- optional `max_clock_slew: float` (default 0.01): how much longer than 20 ms a tick may be made
  while the caller catches up (see `control_loop`); the simulator allows 3.0.

Back-ends are found by name in `BACKENDS` (`register_backend(name, factory)`); the factory takes a
config object with the fields it reads (`omniclone_g1`'s `OmniCloneG1Config`, or `SimBackendOptions` /
`UnitreeBackendConfig` from the commands) and the controller's actuation model. `sim` is `SimBackend`,
`unitree` the DDS back-end; each module is imported only when its back-end is built (DDS loads lazily).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from omniclone.runtime.camera import FrameTimeline
from omniclone.runtime.safety import Targets
from omniclone.embodiment.actuation import MJLAB_ACTUATION, ActuationModel
from omniclone.embodiment.state import RobotState
from omniclone.embodiment.timing import CAMERA_HZ
from omniclone.unitree.config import UnitreeBackendConfig


class BackendError(RuntimeError):
    """A back-end could not connect or lost its robot (its message says what and how to fix it)."""


@runtime_checkable
class RobotBackend(Protocol):
    camera: FrameTimeline | None
    camera_shape: tuple[int, int, int]

    def connect(self) -> None: ...

    def disconnect(self) -> None: ...

    def read_state(self) -> RobotState: ...

    def read_hands(self) -> np.ndarray: ...

    def write_targets(self, targets: Targets) -> None: ...

    def stats(self) -> dict[str, Any]: ...


def _sim(config: Any, actuation: ActuationModel) -> RobotBackend:
    from omniclone.runtime.sim_backend import from_config

    return from_config(config, actuation)


def _unitree(config: Any, actuation: ActuationModel) -> RobotBackend:
    from omniclone.runtime.unitree_backend import from_robot_config

    return from_robot_config(config, actuation)


@dataclass
class BackendConfig:
    """Which back-end a command drives and its settings (`omniclone_g1` passes its own `OmniCloneG1Config` instead)."""

    backend: str = "sim"
    camera: str = "none"  # sim head camera: render | synthetic | none
    camera_fps: float = CAMERA_HZ
    camera_process: bool = True
    hand_time_constant_s: float = 0.1
    control_thread_priority: int = 10  # the sim camera thread runs one below it
    sim_clock: str = "wall"
    scene: str = "empty"  # sim scene: empty or a task scene (embodiment.task_layout.SCENE_NAMES)
    scene_seed: int = 0
    unitree: UnitreeBackendConfig = field(default_factory=UnitreeBackendConfig)


BACKENDS: dict[str, Callable[[Any, ActuationModel], RobotBackend]] = {"sim": _sim, "unitree": _unitree}


def register_backend(name: str, factory: Callable[[Any, ActuationModel], RobotBackend]) -> None:
    """Make `--robot.backend=NAME` build a back-end with `factory(config, actuation)`."""
    BACKENDS[name] = factory


def make_backend(config: Any, actuation: ActuationModel = MJLAB_ACTUATION) -> RobotBackend:
    """The configured back-end, its PD set up for `actuation` (the controller's model: `actuation_of(controller)`)."""
    if config.backend not in BACKENDS:
        raise BackendError(
            f"unknown robot back-end {config.backend!r}; available: {', '.join(sorted(BACKENDS))}"
        )
    return BACKENDS[config.backend](config, actuation)
