"""The furniture, cube and target marker of the task scenes, added with MjSpec and moved per episode without recompiling.

`add_task_objects` builds them once per scene (`pick_place`: a table; `squat_pick_place`: a table and a
low shelf); `apply_layout` writes one `TaskLayout` into a compiled model and its data: furniture and
marker placement and size, the cube's edge, mass, inertia and start pose.
"""

from __future__ import annotations

import mujoco
import numpy as np

from omniclone.embodiment.hand_model import HAND_CONTACT_BIT
from omniclone.embodiment.task_layout import TABLE_TOP_THICKNESS, TASK_NAMES, Slab, TaskLayout, sample_layout

OBJECT_BODY: str = "task_object"
OBJECT_GEOM: str = "task_object"
OBJECT_JOINT: str = "task_object_joint"
TARGET_GEOM: str = "task_target"
TABLE_PREFIX: str = "task_table"
SHELF_PREFIX: str = "task_shelf"
OBJECT_FRICTION: float = 0.5  # plastic; the rubber finger pads (1.0) dominate: MuJoCo takes the larger
FURNITURE_FRICTION: float = 0.8
TARGET_HALF_THICKNESS: float = 0.001
LEG_HALF_WIDTH: float = 0.02
LEG_INSET: float = 0.03

# Robot geoms are contype = conaffinity = 1; hands are contype HAND_CONTACT_BIT, conaffinity 0. Objects,
# furniture and (in task scenes) the floor accept both.
TASK_CONTYPE: int = 1
TASK_CONAFFINITY: int = 1 | HAND_CONTACT_BIT

# Rendered about 1.8x brighter under the head light and the sun; chosen so nothing clips to white in the head camera.
OBJECT_RGBA: tuple[float, ...] = (0.85, 0.12, 0.04, 1.0)  # red: stands out on wood, floor and hands
TABLE_RGBA: tuple[float, ...] = (0.50, 0.37, 0.24, 1.0)
SHELF_RGBA: tuple[float, ...] = (0.22, 0.30, 0.42, 1.0)
LEG_RGBA: tuple[float, ...] = (0.25, 0.25, 0.25, 1.0)
TARGET_RGBA: tuple[float, ...] = (0.10, 0.55, 0.20, 1.0)


def add_task_objects(spec: mujoco.MjSpec, task: str) -> None:
    """Add the furniture, the free cube and the target marker of `task`, at that task's seed-0 layout."""
    layout = sample_layout(task, 0)
    _add_slab(spec, TABLE_PREFIX, layout.table, TABLE_RGBA)
    if layout.shelf is not None:
        _add_slab(spec, SHELF_PREFIX, layout.shelf, SHELF_RGBA)
    body = spec.worldbody.add_body(name=OBJECT_BODY, pos=list(layout.object_pos))
    body.add_freejoint(name=OBJECT_JOINT)
    half = layout.object_edge / 2
    geom = body.add_geom(
        name=OBJECT_GEOM,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[half, half, half],
        mass=layout.object_mass,
        rgba=list(OBJECT_RGBA),
        contype=TASK_CONTYPE,
        conaffinity=TASK_CONAFFINITY,
        condim=3,
    )
    geom.friction[0] = OBJECT_FRICTION
    t = layout.target_half_size
    spec.worldbody.add_geom(
        name=TARGET_GEOM,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[t, t, TARGET_HALF_THICKNESS],
        pos=_target_pos(layout),
        rgba=list(TARGET_RGBA),
        contype=0,
        conaffinity=0,
        group=0,
    )


def task_of_model(model: mujoco.MjModel) -> str | None:
    """The task a compiled scene was built for, or None for the empty scene."""
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY) < 0:
        return None
    has_shelf = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, SHELF_PREFIX) >= 0
    return TASK_NAMES[1] if has_shelf else TASK_NAMES[0]


def task_geom_ids(model: mujoco.MjModel) -> list[int]:
    """Ids of the geoms `apply_layout` moves or resizes in the model (furniture, marker, cube); [] in the empty scene."""
    prefixes = (OBJECT_GEOM, TARGET_GEOM, TABLE_PREFIX, SHELF_PREFIX)
    return [g for g in range(model.ngeom) if (model.geom(g).name or "").startswith(prefixes)]


def apply_layout(model: mujoco.MjModel, data: mujoco.MjData, layout: TaskLayout) -> None:
    """Write `layout` into a compiled task scene: furniture, marker, cube size/mass/inertia and the cube's pose at rest."""
    task = task_of_model(model)
    if task != layout.task:
        raise ValueError(f"layout is for {layout.task!r} but the scene was built for {task!r}")
    _place_slab(model, TABLE_PREFIX, layout.table)
    if layout.shelf is not None:
        _place_slab(model, SHELF_PREFIX, layout.shelf)
    t = model.geom(TARGET_GEOM).id
    model.geom_pos[t] = _target_pos(layout)
    _set_box_size(model, t, (layout.target_half_size, layout.target_half_size, TARGET_HALF_THICKNESS))
    g = model.geom(OBJECT_GEOM).id
    b = model.body(OBJECT_BODY).id
    half = layout.object_edge / 2
    _set_box_size(model, g, (half, half, half))
    refresh_body_bvh(model, 0)  # the world body holds furniture and marker
    refresh_body_bvh(model, b)
    model.body_mass[b] = layout.object_mass
    model.body_inertia[b] = layout.object_mass * layout.object_edge**2 / 6.0
    mujoco.mj_setConst(model, mujoco.MjData(model))  # mass-dependent constants (constraint impedance); scratch data
    j = model.joint(OBJECT_JOINT)
    qa, va = int(j.qposadr[0]), int(j.dofadr[0])
    data.qpos[qa : qa + 3] = layout.object_pos
    data.qpos[qa + 3 : qa + 7] = [np.cos(layout.object_yaw / 2), 0.0, 0.0, np.sin(layout.object_yaw / 2)]
    data.qvel[va : va + 6] = 0.0


def _target_pos(layout: TaskLayout) -> list[float]:
    x, y, z = layout.target_centre
    return [x, y, z + TARGET_HALF_THICKNESS]


def _slab_boxes(prefix: str, slab: Slab) -> list[tuple[str, tuple[float, float, float], tuple[float, float, float]]]:
    """(name, centre, half size) of a slab's top and its four legs down to the floor."""
    x, y, top = slab.top_centre
    hx, hy = slab.half_size
    boxes = [(prefix, (x, y, top - TABLE_TOP_THICKNESS / 2), (hx, hy, TABLE_TOP_THICKNESS / 2))]
    leg_h = (top - TABLE_TOP_THICKNESS) / 2
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        centre = (x + sx * (hx - LEG_INSET), y + sy * (hy - LEG_INSET), leg_h)
        boxes.append((f"{prefix}_leg{i}", centre, (LEG_HALF_WIDTH, LEG_HALF_WIDTH, leg_h)))
    return boxes


def _add_slab(spec: mujoco.MjSpec, prefix: str, slab: Slab, rgba) -> None:
    for name, centre, half in _slab_boxes(prefix, slab):
        geom = spec.worldbody.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=list(centre),
            size=list(half),
            rgba=list(rgba if name == prefix else LEG_RGBA),
            contype=TASK_CONTYPE,
            conaffinity=TASK_CONAFFINITY,
            condim=3,
        )
        geom.friction[0] = FURNITURE_FRICTION


def _place_slab(model: mujoco.MjModel, prefix: str, slab: Slab) -> None:
    for name, centre, half in _slab_boxes(prefix, slab):
        g = model.geom(name).id
        model.geom_pos[g] = centre
        _set_box_size(model, g, half)


def refresh_body_bvh(model: mujoco.MjModel, body: int) -> None:
    """Recompute the bounding-volume tree of `body`'s geoms (in the body frame) from their current pos, quat and
    geom_aabb: the collision mid phase culls geom pairs by these boxes, which compiling computes and resizing or
    moving a geom does not. A stale box smaller than its geom lets a contact start only once the geom has sunk
    through the difference, and the cube then chatters on the table (measured: 1.3 mm deep, 0.06 m/s)."""
    adr, num = int(model.body_bvhadr[body]), int(model.body_bvhnum[body])
    if num <= 0:
        return
    to_inertial = _quat_matrix(model.body_iquat[body]).T  # the tree lives in the body's inertial frame

    def node_box(i: int) -> tuple[np.ndarray, np.ndarray]:  # (lo, hi) of node adr + i, its children first
        geom = int(model.bvh_nodeid[adr + i])
        if geom >= 0:
            rot = to_inertial @ _quat_matrix(model.geom_quat[geom])
            centre = to_inertial @ (model.geom_pos[geom] - model.body_ipos[body]) + rot @ model.geom_aabb[geom, :3]
            half = np.abs(rot) @ model.geom_aabb[geom, 3:]
            lo, hi = centre - half, centre + half
        else:
            boxes = [node_box(int(c)) for c in model.bvh_child[adr + i] if c >= 0]
            lo = np.min([b[0] for b in boxes], axis=0)
            hi = np.max([b[1] for b in boxes], axis=0)
        model.bvh_aabb[adr + i] = [*(lo + hi) / 2, *(hi - lo) / 2]
        return lo, hi

    node_box(0)


def _quat_matrix(quat: np.ndarray) -> np.ndarray:
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, quat)
    return out.reshape(3, 3)


def _set_box_size(model: mujoco.MjModel, geom: int, half: tuple[float, float, float]) -> None:
    """Resize a box geom in a compiled model, with the bounding sphere and box the collision broad phase uses
    (its body's bounding-volume tree: `refresh_body_bvh`)."""
    model.geom_size[geom] = half
    model.geom_rbound[geom] = float(np.linalg.norm(half))
    model.geom_aabb[geom] = [0.0, 0.0, 0.0, *half]
