"""A pick-and-place as whole-body targets: what a human operator's body does, phase by phase, from the task layout.

The plan is OmniBench's `MotionTargets` (feet planted, torso, pelvis height, the right wrist's position
and orientation) plus the 12 hand closures and the phase timeline: settle, pre-grasp, approach, close,
lift, carry, place, release, retract, home. `squat_pick_place` lowers the pelvis for the low shelf
during the pre-grasp and rises during the lift. The left hand stays at its default pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omniclone import rotations as rot
from omniclone.bench.motiongen.curves import Profile, min_jerk
from omniclone.bench.motiongen.hands import HandWaypoint, hand_path
from omniclone.bench.motiongen.stance import planted_feet
from omniclone.bench.motiongen.targets import MotionTargets, heading_quat
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS
from omniclone.embodiment.hand_model import POWER_GRASP_DURATION_S, power_grasp_closures, power_release_closures
from omniclone.embodiment.task_layout import TaskLayout
from omniclone.embodiment.timing import POLICY_HZ

RIGHT = 1  # the picking hand (embodiment.bodies.HANDS order: left, right)
STAND_PELVIS_Z: float = 0.74
STANCE_WIDTH: float = 0.26
LIFT_HEIGHT: float = 0.10  # m the cube is raised above its support before carrying
# The hand comes from the side, palm towards the cube: the pre-grasp pose stands APPROACH_DISTANCE off the grasp
# pose against the palm's normal and PRE_GRASP_RISE above it; the grasp pose keeps GRASP_STANDOFF off the cube
# (the grasp holds from 0 to 1 cm off the palm, and a palm that lands on the cube's top edge does not).
APPROACH_DISTANCE: float = 0.05
PRE_GRASP_RISE: float = 0.02
GRASP_STANDOFF: float = 0.0
# After the release the open hand backs off the cube's side farther than it came in, and higher: fingers still
# opening or a wrist that sways on the way home must not brush the cube it just set down.
RETRACT_DISTANCE: float = 0.10
RETRACT_RISE: float = 0.05
# m: the cube's bottom is this far above the table top when it is let go. A cube pressed into the table (the
# earlier -4 mm) loaded the fingers on it, so one stayed jammed half closed and flicked the cube off the target
# as the hand backed away; from 5 mm it drops onto the table.
PLACE_CLEARANCE: float = 0.005
CLEARANCE_REACH: float = 0.03  # m ahead of its rest the wrist rises to before it reaches out over the furniture
CLEARANCE_HEIGHT: float = 0.12  # m above the surface it works on, the wrist's height there
REACH_LEAN: float = 0.3  # rad of torso pitch for a reach 0.25 m ahead of the wrist's rest (0.15: the far cubes out of reach)
SQUAT_TORSO_PITCH: float = 0.35  # rad of torso pitch at the deepest squat (pelvis 0.36 m), in proportion to the depth
SQUAT_PELVIS_PITCH: float = 0.5  # rad of pelvis pitch at the deepest squat
TWIST_GAIN: float = 0.9  # rad of chest yaw per m the right wrist works left of its default position


@dataclass(frozen=True)
class HandGrasp:
    """Where a grasped cube sits relative to the wrist-yaw link, and the wrist orientation that presents the palm to it."""

    object_in_wrist: tuple[float, float, float]  # cube centre in the wrist-yaw link frame when grasped (m)
    wrist_quat: tuple[float, float, float, float]  # world orientation of the wrist-yaw link for the grasp (w x y z), cube yaw 0
    palm_normal: tuple[float, float, float]  # the palm face's normal in the wrist-yaw link frame (the approach direction)


@dataclass(frozen=True)
class Phase:
    name: str
    start: float  # s
    end: float  # s


@dataclass
class TaskPlan:
    """Whole-body targets at 50 Hz, the hand closures (T, 12) and the phase timeline."""

    targets: MotionTargets
    closure: np.ndarray
    phases: tuple[Phase, ...]
    layout: TaskLayout
    object_offset: np.ndarray  # (3,) world: from the right wrist to the held cube's centre, as planned

    @property
    def duration(self) -> float:
        return self.phases[-1].end

    def holding(self, t: float) -> bool:
        """Whether the hand carries the cube at time t (from the lift to the end of the place)."""
        return self.phase_at(t) in HOLDING_PHASES

    def phase_at(self, t: float) -> str:
        for p in self.phases:
            if t < p.end:
                return p.name
        return self.phases[-1].name


# The last 5 cm to the cube take this long: the tracked body sways 2-4 cm towards the cube while the arm reaches, and
# a faster hand got there before the operator's correction had taken that out, so the palm struck the cube.
APPROACH_S: float = 3.0
# (name, duration s): the operator's timeline; a squat task takes longer to descend and rise.
PHASES: tuple[tuple[str, float], ...] = (
    ("settle", 1.0), ("raise", 0.8), ("level", 0.6), ("pre_grasp", 1.2), ("approach", APPROACH_S), ("settle_grasp", 0.8),
    ("close", POWER_GRASP_DURATION_S + 0.2), ("lift", 1.0), ("carry", 1.6), ("hover", 0.6), ("place", 1.2), ("settle_place", 0.5), ("release", 0.7),
    ("retract", 0.9), ("withdraw", 1.0), ("unlevel", 0.6), ("home", 1.0), ("rest", 1.0),
)
HOLDING_PHASES: frozenset[str] = frozenset({"lift", "carry", "hover", "place", "settle_place"})
SQUAT_EXTRA_S: dict[str, float] = {"pre_grasp": 1.2, "lift": 3.6}  # a faster rise from the squat shook the cube loose


def _timeline(squat: bool) -> tuple[Phase, ...]:
    out, t = [], 0.0
    for name, d in PHASES:
        d += SQUAT_EXTRA_S.get(name, 0.0) if squat else 0.0
        out.append(Phase(name, t, t + d))
        t += d
    return tuple(out)


def squat_pelvis_height(support_top_z: float) -> float:
    """Pelvis height for working on a surface at `support_top_z`: standing for a table, lower for a shelf."""
    return float(np.clip(STAND_PELVIS_Z - 0.9 * max(0.72 - support_top_z, 0.0), 0.36, STAND_PELVIS_Z))


def plan_task(layout: TaskLayout, grasp: HandGrasp, home_wrists: np.ndarray, home_wrist_quat: np.ndarray, fps: float = POLICY_HZ) -> TaskPlan:
    """The plan for one episode. `home_wrists` (2, 3) / `home_wrist_quat` (2, 4): the wrists at the default pose
    (`tasks.grasp.home_wrists`); `grasp`: how the right hand holds the cube (`tasks.grasp.right_hand_grasp`)."""
    squat = layout.shelf is not None
    phases = _timeline(squat)
    by_name = {p.name: p for p in phases}
    T = int(round(phases[-1].end * fps)) + 1
    t = np.arange(T) / fps
    q_grasp = rot.quat_mul(rot.yaw_to_quat(np.array(layout.object_yaw)), np.asarray(grasp.wrist_quat, dtype=np.float64))
    offset = rot.quat_apply(q_grasp, np.asarray(grasp.object_in_wrist, dtype=np.float64))  # wrist -> cube centre, world
    obj = np.asarray(layout.object_pos, dtype=np.float64)
    target = np.asarray(layout.target_centre, dtype=np.float64) + np.array([0, 0, layout.object_edge / 2 + PLACE_CLEARANCE])
    normal = rot.quat_apply(q_grasp, np.asarray(grasp.palm_normal, dtype=np.float64))  # world, towards the cube
    grasp_w = obj - offset - GRASP_STANDOFF * normal
    # Off a low shelf the cube rises with the body to above the table top before it is carried over.
    lift_w = grasp_w + [0, 0, max(LIFT_HEIGHT, layout.table.top_centre[2] + LIFT_HEIGHT - layout.support_top_z)]
    place_w = target - offset
    carry_w = place_w + [0, 0, max(LIFT_HEIGHT, lift_w[2] - place_w[2])]
    pre_w = grasp_w - APPROACH_DISTANCE * normal + [0, 0, PRE_GRASP_RISE]
    retract_w = place_w - RETRACT_DISTANCE * normal + [0, 0, RETRACT_RISE]  # off the cube's side first, farther and higher than the approach came in
    home = np.asarray(home_wrists[RIGHT], dtype=np.float64)
    # The hand rests below the table top, fingers pointing down and forward. It rises near the body (and moves to
    # the side of the cube), levels its fingers there, and only then reaches out over the furniture; on the way
    # back it returns near the body before it turns its fingers down and lowers: the fingers never meet an edge.
    clear_z = layout.support_top_z + CLEARANCE_HEIGHT
    raise_w = np.array([home[0] + CLEARANCE_REACH, pre_w[1], max(home[2], pre_w[2], clear_z)])
    withdraw_w = np.array([home[0] + CLEARANCE_REACH, retract_w[1], max(home[2], retract_w[2], layout.table.top_centre[2] + CLEARANCE_HEIGHT)])
    waypoints = [  # (time the pose is reached, wrist position)
        (by_name["settle"].end, home), (by_name["raise"].end, raise_w), (by_name["level"].end, raise_w), (by_name["pre_grasp"].end, pre_w),
        (by_name["approach"].end, grasp_w), (by_name["close"].end, grasp_w), (by_name["lift"].end, lift_w),
        (by_name["carry"].end, carry_w), (by_name["hover"].end, carry_w), (by_name["place"].end, place_w), (by_name["release"].end, place_w),
        (by_name["retract"].end, retract_w), (by_name["withdraw"].end, withdraw_w), (by_name["unlevel"].end, withdraw_w),
        (by_name["home"].end, home),
    ]
    left = tuple(float(v) for v in home_wrists[0])
    # hand_path's body frame is the world's here: the robot stands at the origin facing +x
    hand_pos = hand_path([HandWaypoint(tw, left, tuple(float(v) for v in pw)) for tw, pw in waypoints], t)
    wrist = hand_pos[:, RIGHT]
    # Orientation: from the default wrist pose to the grasp orientation while `level`, back while `unlevel`.
    s_in = min_jerk((t - by_name["level"].start) / (by_name["level"].end - by_name["level"].start))
    s_out = min_jerk((t - by_name["unlevel"].start) / (by_name["unlevel"].end - by_name["unlevel"].start))
    q_home = np.asarray(home_wrist_quat[RIGHT], dtype=np.float64)
    wrist_q = np.stack([rot.quat_slerp(q_home, q_grasp, float(a * (1 - b))) for a, b in zip(s_in, s_out)])
    hand_quat = np.stack([np.broadcast_to(home_wrist_quat[0], (T, 4)), wrist_q], axis=1)
    hand_weight = np.zeros((T, 2))
    hand_weight[:, RIGHT] = 1.0
    # Pelvis: down to the work height with the pre-grasp (a squat for the shelf), up again with the lift.
    work_z = squat_pelvis_height(layout.support_top_z)
    z = Profile(0.0, STAND_PELVIS_Z).hold(by_name["pre_grasp"].start)  # (Profile needs a positive hold: "settle" + "raise" + "level")
    z.to(work_z, by_name["pre_grasp"].end - by_name["pre_grasp"].start)
    z.hold(by_name["lift"].start - by_name["approach"].start).to(STAND_PELVIS_Z, by_name["lift"].end - by_name["lift"].start)
    pelvis_z = z(t)
    depth = (STAND_PELVIS_Z - pelvis_z) / max(STAND_PELVIS_Z - 0.36, 1e-6)
    reach = np.clip((wrist[:, 0] - home[0]) / 0.25, 0.0, 1.0)  # lean into forward reaches
    torso_pitch = REACH_LEAN * reach + SQUAT_TORSO_PITCH * depth
    twist = np.clip(TWIST_GAIN * (wrist[:, 1] - home[1]), -0.6, 0.6)  # turn the chest towards the hand's work
    foot_pos, foot_quat = planted_feet(T, np.zeros(2), 0.0, STANCE_WIDTH, 0.15 if squat else 0.0)
    root_pos = np.column_stack([np.zeros(T), np.zeros(T), pelvis_z])
    root_quat = heading_quat(0.3 * twist, SQUAT_PELVIS_PITCH * depth + 0.05 * reach)
    torso_quat = heading_quat(twist, torso_pitch)
    targets = MotionTargets(
        fps, root_pos, root_quat, foot_pos, foot_quat, torso_quat=torso_quat, hand_pos=hand_pos,
        hand_weight=hand_weight, hand_quat=hand_quat, posture=np.tile(DEFAULT_JOINT_POS, (T, 1)), balance=True,
        name=f"{layout.task}-seed{layout.seed}", meta={"task": layout.task, "seed": layout.seed},
    )
    return TaskPlan(targets, _closures(t, by_name), phases, layout, offset)


def _closures(t: np.ndarray, by_name: dict[str, Phase]) -> np.ndarray:
    """(T, 12) closure fractions: the right hand's power grasp (`hand_model.power_grasp_closures`: thumb turned in
    first, then fingers and thumb bend) from the start of `close`, and its reverse (`power_release_closures`) from
    the start of `release`; the left hand stays open."""
    close, release = by_name["close"], by_name["release"]
    return np.stack([power_release_closures("right", float(ti - release.start)) if ti >= release.start
                     else power_grasp_closures("right", float(ti - close.start)) for ti in t])
