"""Where the furniture and the object of a task scene are, as data: one seeded draw per episode.

The robot starts at the origin facing +x. `pick_place` puts a table across the robot's front;
`squat_pick_place` moves the table to the robot's right front and puts a low shelf in front of the
robot, on which the object starts, so the robot must squat to reach it. The object is a cube picked
with the right hand; the target is a square zone marked on the table top, to the right of the cube.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TASK_NAMES: tuple[str, ...] = ("pick_place", "squat_pick_place")
EMPTY_SCENE: str = "empty"
SCENE_NAMES: tuple[str, ...] = (EMPTY_SCENE, *TASK_NAMES)

TABLE_TOP_Z: float = 0.75
TABLE_TOP_THICKNESS: float = 0.04
SHELF_TOP_Z: float = 0.40
TARGET_HALF_SIZE: float = 0.05  # the target zone is a 10 cm square
OBJECT_EDGE_RANGE: tuple[float, float] = (0.05, 0.06)  # m; a cube the hand's fingers close around
OBJECT_MASS_RANGE: tuple[float, float] = (0.10, 0.20)  # kg
MIN_OBJECT_TARGET_DISTANCE: float = 0.12  # m between the object's start and the target centre (xy)

TASK_STRINGS: dict[str, str] = {
    "pick_place": "pick up the cube from the table and place it in the marked zone",
    "squat_pick_place": "squat, pick up the cube from the low shelf and place it in the marked zone on the table",
}


@dataclass(frozen=True)
class Slab:
    """A horizontal box resting on the floor: centre of its top face (x, y, z) and half extents (x, y)."""

    top_centre: tuple[float, float, float]
    half_size: tuple[float, float]


@dataclass(frozen=True)
class TaskLayout:
    """One episode's task scene: furniture, the cube's start pose and the target zone."""

    task: str
    seed: int
    table: Slab
    shelf: Slab | None  # squat_pick_place only
    object_edge: float  # m, cube edge length
    object_mass: float  # kg
    object_pos: tuple[float, float, float]  # cube centre at rest on its support
    object_yaw: float  # rad about z
    target_centre: tuple[float, float, float]  # on the table top
    target_half_size: float = TARGET_HALF_SIZE

    @property
    def task_string(self) -> str:
        return TASK_STRINGS[self.task]

    @property
    def support_top_z(self) -> float:
        """Height of the surface the cube starts on."""
        return (self.shelf or self.table).top_centre[2]


# Where the cube's centre starts (x, y ranges, m; the robot stands at the origin facing +x). On the low shelf
# the cube stays at or left of the robot's middle: reaching that low to the right of it, the default tracker
# stepped back out of its squat in 14-15 of 20 episodes (docs/tasks.md).
OBJECT_XY_RANGES: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "pick_place": ((0.34, 0.39), (-0.06, 0.0)),
    "squat_pick_place": ((0.34, 0.39), (0.0, 0.04)),
}


def _table(task: str) -> Slab:
    if task == "pick_place":
        return Slab((0.50, 0.0, TABLE_TOP_Z), (0.20, 0.45))
    return Slab((0.50, -0.38, TABLE_TOP_Z), (0.20, 0.24))


def _shelf(task: str) -> Slab | None:
    return Slab((0.44, 0.0, SHELF_TOP_Z), (0.14, 0.12)) if task == "squat_pick_place" else None


def sample_layout(task: str, seed: int) -> TaskLayout:
    """The layout of `task` for episode seed `seed` (the same seed gives the same layout)."""
    if task not in TASK_NAMES:
        raise ValueError(f"unknown task {task!r}; expected one of {', '.join(TASK_NAMES)}")
    rng = np.random.default_rng(seed)
    edge = float(rng.uniform(*OBJECT_EDGE_RANGE))
    mass = float(rng.uniform(*OBJECT_MASS_RANGE))
    yaw = float(rng.uniform(-0.3, 0.3))
    table, shelf = _table(task), _shelf(task)
    obj_x, obj_y = OBJECT_XY_RANGES[task]
    obj_xy = (rng.uniform(*obj_x), rng.uniform(*obj_y))
    if task == "pick_place":
        support_z = table.top_centre[2]
        target_y = (-0.22, -0.16)  # within the right hand's reach at table height
    else:
        support_z = shelf.top_centre[2]
        target_y = (-0.22, -0.19)  # inside the right-front table's edge
    while True:
        target_xy = (rng.uniform(0.35, 0.40), rng.uniform(*target_y))
        if np.hypot(target_xy[0] - obj_xy[0], target_xy[1] - obj_xy[1]) >= MIN_OBJECT_TARGET_DISTANCE:
            break
    return TaskLayout(
        task=task,
        seed=int(seed),
        table=table,
        shelf=shelf,
        object_edge=edge,
        object_mass=mass,
        object_pos=(float(obj_xy[0]), float(obj_xy[1]), support_z + edge / 2),
        object_yaw=yaw,
        target_centre=(float(target_xy[0]), float(target_xy[1]), table.top_centre[2]),
    )


def check_scene_name(scene: str, where: str = "scene") -> str:
    """`scene` if it names a scene, else a ValueError naming the choices."""
    if scene not in SCENE_NAMES:
        raise ValueError(f"{where} must be one of {', '.join(SCENE_NAMES)}, got {scene!r}")
    return scene
