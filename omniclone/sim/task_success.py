"""Whether a pick-and-place episode succeeded, judged on the simulated state at its end.

Success needs all four: the cube's centre inside the target square, the cube resting on the table top
(at its own half edge above it, nearly still), no finger or palm touching it, and the robot upright
(torso high enough and not tilted over).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from omniclone.embodiment.bodies import ANCHOR_BODY
from omniclone.embodiment.hand_model import is_hand_geom
from omniclone.embodiment.task_layout import TaskLayout
from omniclone.embodiment.task_scene import OBJECT_GEOM
from omniclone.sim.g1sim import G1Sim

RESTING_HEIGHT_TOLERANCE: float = 0.01  # m between the cube's centre and table top + edge / 2
RESTING_MAX_SPEED: float = 0.05  # m/s
RESTING_MAX_ANGULAR_SPEED: float = 0.5  # rad/s
UPRIGHT_MIN_TORSO_HEIGHT: float = 0.6  # m, torso_link origin (0.80 standing, ~0.35 in a deep squat)
UPRIGHT_MAX_TORSO_TILT: float = 0.6  # rad between the torso's z axis and the vertical


@dataclass(frozen=True)
class TaskOutcome:
    """The verdict of one episode and the figures behind it."""

    success: bool
    object_in_zone: bool  # cube centre inside the target square (xy)
    object_resting: bool  # on the table top, slow
    released: bool  # no hand geom touches the cube
    robot_upright: bool
    object_xy_error: float  # m, cube centre to target centre in the horizontal plane
    object_height_error: float  # m, cube centre minus (table top + edge / 2)
    object_speed: float  # m/s
    torso_height: float  # m
    torso_tilt: float  # rad

    @property
    def unmet(self) -> tuple[str, ...]:
        """The conditions that failed, as short names, most basic first (empty on success)."""
        return tuple(name for ok, name in ((self.robot_upright, "fell"), (self.released, "not released"),
                                           (self.object_in_zone, "outside the zone"), (self.object_resting, "not resting")) if not ok)

    @property
    def failure(self) -> str:
        """What failed, in words ("" on success): every unmet condition, most basic first."""
        words = {"fell": "robot fell", "not released": "cube still in the hand",
                 "outside the zone": f"cube {100 * self.object_xy_error:.0f} cm from the target centre, outside the zone",
                 "not resting": "cube not resting on the table"}
        return "; ".join(words[name] for name in self.unmet)

    def episode_fields(self) -> dict[str, object]:
        """The outcome as columns of a dataset's episode row (meta/episodes): plain bools, floats and a string."""
        return {"task_success": bool(self.success), "task_failure": self.failure, "task_object_in_zone": bool(self.object_in_zone),
                "task_object_resting": bool(self.object_resting), "task_released": bool(self.released),
                "task_robot_upright": bool(self.robot_upright), "task_object_xy_error_m": float(self.object_xy_error)}


def task_outcome(sim: G1Sim, layout: TaskLayout) -> TaskOutcome:
    """Judge the current state of a task-scene `sim` against `layout` (call at episode end)."""
    pos, _ = sim.object_pose()
    lin, ang = sim.object_velocity()
    dxy = pos[:2] - np.asarray(layout.target_centre[:2])
    in_zone = bool(np.all(np.abs(dxy) <= layout.target_half_size))
    height_error = float(pos[2] - (layout.table.top_centre[2] + layout.object_edge / 2))
    speed = float(np.linalg.norm(lin))
    resting = abs(height_error) <= RESTING_HEIGHT_TOLERANCE and speed <= RESTING_MAX_SPEED and float(np.linalg.norm(ang)) <= RESTING_MAX_ANGULAR_SPEED
    released = not hand_touches_object(sim.model, sim.data)
    torso = sim.model.body(ANCHOR_BODY).id
    torso_height = float(sim.data.xpos[torso, 2])
    torso_tilt = float(np.arccos(np.clip(sim.data.xmat[torso, 8], -1.0, 1.0)))
    upright = torso_height >= UPRIGHT_MIN_TORSO_HEIGHT and torso_tilt <= UPRIGHT_MAX_TORSO_TILT
    return TaskOutcome(
        success=in_zone and resting and released and upright,
        object_in_zone=in_zone,
        object_resting=resting,
        released=released,
        robot_upright=upright,
        object_xy_error=float(np.linalg.norm(dxy)),
        object_height_error=height_error,
        object_speed=speed,
        torso_height=torso_height,
        torso_tilt=torso_tilt,
    )


def hand_touches_object(model: mujoco.MjModel, data: mujoco.MjData) -> bool:
    """Whether any finger, thumb or palm geom is in contact with the task cube (contacts of the last step)."""
    obj = model.geom(OBJECT_GEOM).id
    for i in range(data.ncon):
        g1, g2 = int(data.contact.geom1[i]), int(data.contact.geom2[i])
        other = g2 if g1 == obj else g1 if g2 == obj else -1
        if other >= 0 and is_hand_geom(model.geom(other).name):
            return True
    return False
