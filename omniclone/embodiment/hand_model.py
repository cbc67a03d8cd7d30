"""Physical Inspire-RH56-like hands on the G1's wrists, added with MjSpec: palm, 4 two-phalanx fingers, a 2-DoF thumb.

Each `*_wrist_yaw_link` loses its rubber hand (visual mesh and capsule) and gains a box palm, four fingers
(a proximal phalanx on an actuated flexion joint, an intermediate phalanx coupled to it by a joint
equality with the RH56 linkage ratio) and a thumb (an actuated rotation joint, an actuated bend joint,
a distal phalanx coupled to the bend). Six position actuators per hand are named after HAND_JOINT_NAMES;
their setpoints are `hands.closure_to_angle(closure)`.

Link frame facts (read off the rubber-hand mesh): the hand points along +x of the wrist-yaw link, the
fingers spread along z with the thumb at +z, and the palm faces +y on the right hand, -y on the left.
Hand geoms collide with task objects and furniture only (contype HAND_CONTACT_BIT, conaffinity 0): never
with the robot (contype = conaffinity = 1) nor with each other.
"""

from __future__ import annotations

import mujoco
import numpy as np

from omniclone.embodiment.spec_tools import add_position_actuator
from omniclone.embodiment.hands import HAND_ACTUATORS, HAND_CLOSED_ANGLE_PER_HAND, HAND_JOINT_NAMES

HAND_SIDES: tuple[str, ...] = ("left", "right")
HAND_CONTACT_BIT: int = 2  # hands' contype; task objects and furniture set it in their conaffinity
HAND_FRICTION: float = 1.0  # rubber finger pads
HAND_CONDIM: int = 3

# Geometry in the wrist-yaw link frame of the right hand (the left hand mirrors y). Metres.
PALM_CENTRE: tuple[float, float, float] = (0.095, 0.0, 0.0)
PALM_HALF_SIZE: tuple[float, float, float] = (0.050, 0.016, 0.034)  # length, thickness, width
FINGER_ROOT_X: float = 0.145  # the palm's distal edge
FINGER_ROOT_Y: float = 0.006
FINGER_ROOT_Z: dict[str, float] = {"index": 0.0255, "middle": 0.0085, "ring": -0.0085, "pinky": -0.0255}
PROXIMAL_LENGTH: float = 0.032
INTERMEDIATE_LENGTH: float = 0.036
FINGER_RADIUS: tuple[float, float] = (0.0075, 0.007)  # proximal, intermediate capsules
# Intermediate / proximal angle of the RH56 four-bar linkage (MuJoCo Menagerie's inspire_hand equalities).
FINGER_COUPLING: dict[str, float] = {"index": 1.13, "middle": 1.13, "ring": 1.08, "pinky": 1.15}
THUMB_BASE: tuple[float, float, float] = (0.062, 0.014, -0.008)  # on the palm face, at the wrist end
THUMB_BEND_OFFSET: float = 0.012  # from the rotation axis to the bend joint
THUMB_PROXIMAL_LENGTH: float = 0.045
THUMB_DISTAL_LENGTH: float = 0.030
THUMB_RADIUS: tuple[float, float] = (0.009, 0.008)
THUMB_DISTAL_COUPLING: float = 1.0  # distal / bend angle

# Masses (kg); the palm adds none: the wrist-yaw link's inertia already includes the G1's rubber hand.
PROXIMAL_MASS: float = 0.010
INTERMEDIATE_MASS: float = 0.007
THUMB_BASE_MASS: float = 0.006
THUMB_PROXIMAL_MASS: float = 0.012
THUMB_DISTAL_MASS: float = 0.006
HAND_ADDED_MASS: float = 4 * (PROXIMAL_MASS + INTERMEDIATE_MASS) + THUMB_BASE_MASS + THUMB_PROXIMAL_MASS + THUMB_DISTAL_MASS

# Drives: position servos at physics rate, torque-limited like the RH56's linear actuators (~10 N at a fingertip).
FINGER_KP: float = 2.0  # N m / rad
FINGER_KD: float = 0.05
FINGER_EFFORT: float = 0.5  # N m
THUMB_KP: float = 3.0
THUMB_KD: float = 0.06
THUMB_EFFORT: float = 0.8
HAND_JOINT_ARMATURE: float = 0.001  # reflected rotor inertia of the lead-screw drives; keeps the light links stable
HAND_JOINT_DAMPING: float = 0.02

# Where a power-grasped cube's centre sits in the wrist-yaw link frame (right hand; left: y negated), for a
# cube of edge `edge`: against the palm face, between the thumb and the curled fingers, 12 mm towards the
# pinky so the hand's lower edge clears the table when the cube rests on it.
GRASP_X: float = 0.105
GRASP_Z: float = -0.012
NOMINAL_GRASP_EDGE: float = 0.055

# The closing order a power grasp needs: the thumb rotates in first, clear of the cube, then fingers and thumb
# bend close together at about the RH56's speed. Closing all six at once lets the bending thumb sweep the
# cube away before it has rotated in (0 of 10 seeded grasps held that way, 10 of 10 with this schedule).
POWER_GRASP_THUMB_ROTATION_S: float = 0.3  # thumb rotation 0 -> 1
POWER_GRASP_CLOSE_START_S: float = 0.5
POWER_GRASP_CLOSE_S: float = 0.5  # fingers and thumb bend 0 -> 1
POWER_GRASP_DURATION_S: float = POWER_GRASP_CLOSE_START_S + POWER_GRASP_CLOSE_S
# Letting go runs the grasp backwards: fingers and thumb bend open first, then the thumb rotates out. Opening all
# six at once lets the still-curled thumb swing across the cube as it rotates out and shove it off its place.
POWER_RELEASE_OPEN_S: float = 0.35  # fingers and thumb bend 1 -> 0
POWER_RELEASE_THUMB_START_S: float = 0.3
POWER_RELEASE_THUMB_S: float = 0.25  # thumb rotation 1 -> 0
POWER_RELEASE_DURATION_S: float = POWER_RELEASE_THUMB_START_S + POWER_RELEASE_THUMB_S


def _sign(side: str) -> float:
    if side not in HAND_SIDES:
        raise ValueError(f"hand side must be 'left' or 'right', got {side!r}")
    return 1.0 if side == "right" else -1.0


def palm_normal(side: str) -> np.ndarray:
    """Unit normal of the palm face in the `side` wrist-yaw link frame (+y right, -y left)."""
    return np.array([0.0, _sign(side), 0.0])


def grasp_point(side: str, edge: float = NOMINAL_GRASP_EDGE) -> np.ndarray:
    """Point of the `side` wrist-yaw link frame where a power-grasped cube of edge `edge` has its centre."""
    return np.array([GRASP_X, _sign(side) * (PALM_HALF_SIZE[1] + edge / 2), GRASP_Z])


RIGHT_GRASP_POINT: np.ndarray = grasp_point("right")
LEFT_GRASP_POINT: np.ndarray = grasp_point("left")
RIGHT_PALM_NORMAL: np.ndarray = palm_normal("right")
LEFT_PALM_NORMAL: np.ndarray = palm_normal("left")
for _arr in (RIGHT_GRASP_POINT, LEFT_GRASP_POINT, RIGHT_PALM_NORMAL, LEFT_PALM_NORMAL):
    _arr.setflags(write=False)


def power_grasp_closures(side: str, elapsed: float, closures: np.ndarray | None = None) -> np.ndarray:
    """The 12 closures `elapsed` seconds into a power grasp by the `side` hand; the other hand keeps `closures` (default open)."""
    out = np.zeros(len(HAND_JOINT_NAMES)) if closures is None else np.array(closures, dtype=np.float64)
    first = HAND_SIDES.index(side) * len(HAND_ACTUATORS)
    close = float(np.clip((elapsed - POWER_GRASP_CLOSE_START_S) / POWER_GRASP_CLOSE_S, 0.0, 1.0))
    for i, actuator in enumerate(HAND_ACTUATORS):
        out[first + i] = min(1.0, max(0.0, elapsed) / POWER_GRASP_THUMB_ROTATION_S) if actuator == "thumb_rotation" else close
    return out


def power_release_closures(side: str, elapsed: float, closures: np.ndarray | None = None) -> np.ndarray:
    """The 12 closures `elapsed` seconds into letting go of a power grasp by the `side` hand (closed at elapsed <= 0,
    open from POWER_RELEASE_DURATION_S); the other hand keeps `closures` (default open)."""
    out = power_grasp_closures(side, POWER_GRASP_DURATION_S, closures)
    first = HAND_SIDES.index(side) * len(HAND_ACTUATORS)
    bend = 1.0 - float(np.clip(elapsed / POWER_RELEASE_OPEN_S, 0.0, 1.0))
    turn = 1.0 - float(np.clip((elapsed - POWER_RELEASE_THUMB_START_S) / POWER_RELEASE_THUMB_S, 0.0, 1.0))
    for i, actuator in enumerate(HAND_ACTUATORS):
        out[first + i] = turn if actuator == "thumb_rotation" else bend
    return out


def hand_joint_name(side: str, part: str) -> str:
    """Name of a hand joint, e.g. ("right", "index_proximal") -> "right_hand_index_proximal_joint"."""
    return f"{side}_hand_{part}_joint"


# The joint each actuator of HAND_JOINT_NAMES drives (the proximal joint of a finger, the thumb's two joints).
_ACTUATED_PART: dict[str, str] = {
    "pinky": "pinky_proximal",
    "ring": "ring_proximal",
    "middle": "middle_proximal",
    "index": "index_proximal",
    "thumb_bend": "thumb_bend",
    "thumb_rotation": "thumb_rotation",
}
HAND_ACTUATED_JOINTS: tuple[str, ...] = tuple(
    hand_joint_name(side, _ACTUATED_PART[a]) for side in HAND_SIDES for a in HAND_ACTUATORS
)


def is_hand_geom(name: str) -> bool:
    """Whether a geom name belongs to one of the physical hands."""
    return name.startswith(("left_hand_", "right_hand_"))


def add_hands(spec: mujoco.MjSpec) -> None:
    """Replace both rubber hands of the G1 in `spec` by physical hands with 12 position actuators (HAND_JOINT_NAMES order)."""
    for side in HAND_SIDES:
        _remove_rubber_hand(spec, side)
        _build_hand(spec, side)
    for side in HAND_SIDES:
        for actuator in HAND_ACTUATORS:
            thumb = actuator.startswith("thumb")
            add_position_actuator(
                spec,
                f"{side}_hand_{actuator}",
                hand_joint_name(side, _ACTUATED_PART[actuator]),
                THUMB_KP if thumb else FINGER_KP,
                THUMB_KD if thumb else FINGER_KD,
                THUMB_EFFORT if thumb else FINGER_EFFORT,
            )
    assert tuple(a.name for a in spec.actuators[-len(HAND_JOINT_NAMES) :]) == HAND_JOINT_NAMES


def _remove_rubber_hand(spec: mujoco.MjSpec, side: str) -> None:
    link = spec.body(f"{side}_wrist_yaw_link")
    mesh_name = f"{side}_rubber_hand"
    for geom in list(link.geoms):
        if geom.name == f"{side}_hand_collision" or geom.meshname == mesh_name:
            spec.delete(geom)
    spec.delete(spec.mesh(mesh_name))


def _hand_geom(body: mujoco.MjsBody, name: str, mass: float, rgba, **shape) -> None:
    geom = body.add_geom(name=name, rgba=rgba, group=2, contype=HAND_CONTACT_BIT, conaffinity=0, condim=HAND_CONDIM, **shape)
    geom.friction[0] = HAND_FRICTION
    if mass > 0:
        geom.mass = mass
    else:
        geom.density = 0.0


def _hinge(body: mujoco.MjsBody, name: str, axis, upper: float) -> None:
    body.add_joint(
        name=name,
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=axis,
        range=[0.0, upper],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        armature=HAND_JOINT_ARMATURE,
        damping=HAND_JOINT_DAMPING,
    )


def _couple(spec: mujoco.MjSpec, follower: str, leader: str, ratio: float) -> None:
    eq = spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name1=follower, name2=leader)
    eq.name = f"{follower}_coupling"
    eq.data[:5] = [0.0, ratio, 0.0, 0.0, 0.0]


def _build_hand(spec: mujoco.MjSpec, side: str) -> None:
    s = _sign(side)
    link = spec.body(f"{side}_wrist_yaw_link")
    dark, light = [0.12, 0.12, 0.14, 1.0], [0.85, 0.85, 0.88, 1.0]
    box = mujoco.mjtGeom.mjGEOM_BOX
    capsule = mujoco.mjtGeom.mjGEOM_CAPSULE
    _hand_geom(link, f"{side}_hand_palm", 0.0, dark, type=box, pos=list(PALM_CENTRE), size=list(PALM_HALF_SIZE))
    flex_axis = [0.0, 0.0, s]  # +z curls the right fingers towards +y (the palm side); the left mirrors
    for finger, z in FINGER_ROOT_Z.items():
        prox = link.add_body(name=f"{side}_hand_{finger}_proximal", pos=[FINGER_ROOT_X, s * FINGER_ROOT_Y, z])
        _hinge(prox, hand_joint_name(side, f"{finger}_proximal"), flex_axis, HAND_CLOSED_ANGLE_PER_HAND[HAND_ACTUATORS.index(finger)])
        _hand_geom(prox, f"{side}_hand_{finger}_proximal", PROXIMAL_MASS, light, type=capsule, fromto=[0, 0, 0, PROXIMAL_LENGTH, 0, 0], size=[FINGER_RADIUS[0], 0, 0])
        inter = prox.add_body(name=f"{side}_hand_{finger}_intermediate", pos=[PROXIMAL_LENGTH, 0.0, 0.0])
        ratio = FINGER_COUPLING[finger]
        _hinge(inter, hand_joint_name(side, f"{finger}_intermediate"), flex_axis, ratio * HAND_CLOSED_ANGLE_PER_HAND[HAND_ACTUATORS.index(finger)])
        _hand_geom(inter, f"{side}_hand_{finger}_intermediate", INTERMEDIATE_MASS, dark, type=capsule, fromto=[0, 0, 0, INTERMEDIATE_LENGTH, 0, 0], size=[FINGER_RADIUS[1], 0, 0])
        _couple(spec, hand_joint_name(side, f"{finger}_intermediate"), hand_joint_name(side, f"{finger}_proximal"), ratio)
    # Thumb: at rotation 0 it lies beside the palm pointing +z; rotation swings it out of the palm face
    # (about -x on the right, +x on the left), bending then turns its tip towards the fingers (+x).
    base = link.add_body(name=f"{side}_hand_thumb_base", pos=[THUMB_BASE[0], s * THUMB_BASE[1], THUMB_BASE[2]])
    _hinge(base, hand_joint_name(side, "thumb_rotation"), [-s, 0.0, 0.0], HAND_CLOSED_ANGLE_PER_HAND[5])
    _hand_geom(base, f"{side}_hand_thumb_base", THUMB_BASE_MASS, dark, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.011, 0, 0])
    prox = base.add_body(name=f"{side}_hand_thumb_proximal", pos=[0.0, 0.0, THUMB_BEND_OFFSET])
    _hinge(prox, hand_joint_name(side, "thumb_bend"), [0.0, 1.0, 0.0], HAND_CLOSED_ANGLE_PER_HAND[4])
    _hand_geom(prox, f"{side}_hand_thumb_proximal", THUMB_PROXIMAL_MASS, light, type=capsule, fromto=[0, 0, 0, 0, 0, THUMB_PROXIMAL_LENGTH], size=[THUMB_RADIUS[0], 0, 0])
    dist = prox.add_body(name=f"{side}_hand_thumb_distal", pos=[0.0, 0.0, THUMB_PROXIMAL_LENGTH])
    _hinge(dist, hand_joint_name(side, "thumb_distal"), [0.0, 1.0, 0.0], THUMB_DISTAL_COUPLING * HAND_CLOSED_ANGLE_PER_HAND[4])
    _hand_geom(dist, f"{side}_hand_thumb_distal", THUMB_DISTAL_MASS, dark, type=capsule, fromto=[0, 0, 0, 0, 0, THUMB_DISTAL_LENGTH], size=[THUMB_RADIUS[1], 0, 0])
    _couple(spec, hand_joint_name(side, "thumb_distal"), hand_joint_name(side, "thumb_bend"), THUMB_DISTAL_COUPLING)

