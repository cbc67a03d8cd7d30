"""The MuJoCo scene of the C runtime, built programmatically with MjSpec from mjlab's G1 MJCF.

It reproduces what mjlab compiles for its G1 tracking task — the same robot, the same
position actuators (kp, kd, effort clip at physics rate), armature, collision policy and
solver options — and adds what a deployed robot has beyond training: a floor to look at,
the pelvis IMU orientation sensor, and the G1-Comp 2-DoF head carrying the D455 camera.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import mujoco
import numpy as np

from omniclone.embodiment import head as H
from omniclone.embodiment.assets import g1_mjcf_path
from omniclone.embodiment.bodies import ANCHOR_BODY, FOOT_GEOM_PATTERN, PELVIS_IMU_SITE
from omniclone.embodiment.g1 import ARMATURE, DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT, EFFORT_LIMIT, JOINT_NAMES, KD, KP, ROOT_JOINT_NAME
from omniclone.embodiment.hand_model import HAND_ACTUATED_JOINTS, add_hands
from omniclone.embodiment.hands import HAND_DEFAULT, HAND_JOINT_NAMES, closure_to_angle
from omniclone.embodiment.spec_tools import add_position_actuator
from omniclone.embodiment.task_layout import EMPTY_SCENE, check_scene_name
from omniclone.embodiment.task_scene import TASK_CONAFFINITY, add_task_objects
from omniclone.embodiment.timing import PHYSICS_DT
from omniclone.embodiment.visual_meshes import DEFAULT_KEEP_FRACTION, decimated_mesh

# mjlab's tracking-task solver settings (MujocoCfg of make_tracking_env_cfg); the rest are MuJoCo's defaults.
SOLVER_ITERATIONS: int = 10
SOLVER_LS_ITERATIONS: int = 20
FOOT_FRICTION: float = 0.6

# mjlab's FULL_COLLISION policy: every *_collision geom collides (self-collisions included);
# feet use condim 3, priority 1 and friction 0.6; all other robot geoms condim 1.
COLLISION_GEOM_PATTERN: str = r".*_collision"

FLOOR_GEOM_NAME: str = "floor"
IMU_QUAT_SENSOR: str = "imu_quat"
IMU_GYRO_SENSOR: str = "imu_ang_vel"
IMU_ACC_SENSOR: str = "imu_lin_acc"
HEAD_ACTUATOR_PREFIX: str = "head_"


@dataclass(frozen=True)
class SceneOptions:
    """What to build around the robot. Defaults give the deployed robot; `with_head=False` gives mjlab's body.

    `scene` names SCENE_NAMES' entry: "empty" (floor only) or a task scene (furniture, cube, target marker).
    `hands` puts physical fingers on the wrists; None means on for task scenes, off for "empty".
    """

    with_head: bool = True
    with_floor_texture: bool = True
    visual_mesh_fraction: float | None = DEFAULT_KEEP_FRACTION  # None keeps the full STL meshes
    offscreen_width: int = H.HEAD_CAMERA_WIDTH
    offscreen_height: int = H.HEAD_CAMERA_HEIGHT
    scene: str = EMPTY_SCENE
    hands: bool | None = None

    def __post_init__(self) -> None:
        check_scene_name(self.scene)

    @property
    def with_hands(self) -> bool:
        return self.scene != EMPTY_SCENE if self.hands is None else self.hands


def build_g1_spec(options: SceneOptions = SceneOptions()) -> mujoco.MjSpec:
    """MjSpec of the G1 on a floor, with actuators in SDK joint order (ctrl[i] drives JOINT_NAMES[i])."""
    spec = mujoco.MjSpec.from_file(str(g1_mjcf_path()))
    _set_options(spec)
    _apply_collision_policy(spec)
    _add_joint_actuators(spec)
    _add_floor(spec, options.with_floor_texture)
    _add_imu_orientation(spec)
    if options.with_head:
        _add_head(spec)
    if options.with_hands:
        add_hands(spec)
        _set_grasp_contacts(spec)
    if options.scene != EMPTY_SCENE:
        add_task_objects(spec, options.scene)
        spec.geom(FLOOR_GEOM_NAME).conaffinity = TASK_CONAFFINITY  # hands touch the floor too
    _set_visual(spec, options)
    if options.visual_mesh_fraction is not None:
        _decimate_visual_meshes(spec, options.visual_mesh_fraction)
    if options.with_hands or options.scene != EMPTY_SCENE:
        _add_default_keyframe_by_name(spec, options.with_head, options.with_hands)
    else:
        _add_default_keyframe(spec, options.with_head)
    return spec


def build_g1_model(options: SceneOptions = SceneOptions()) -> mujoco.MjModel:
    """The compiled G1 scene."""
    return build_g1_spec(options).compile()


# With fingers, contacts use elliptic friction cones with impratio 10: a carried cube then creeps < 2 mm out of
# the grasp, where mjlab's pyramidal cones let it slide ~1.5 cm in a 1.5 s carry and drop it (docs/task_scenes.md).
GRASP_CONE = mujoco.mjtCone.mjCONE_ELLIPTIC
GRASP_IMPRATIO: float = 10.0


def _set_grasp_contacts(spec: mujoco.MjSpec) -> None:
    spec.option.cone = GRASP_CONE
    spec.option.impratio = GRASP_IMPRATIO


def _set_options(spec: mujoco.MjSpec) -> None:
    spec.option.timestep = PHYSICS_DT
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.option.jacobian = mujoco.mjtJacobian.mjJAC_AUTO
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.iterations = SOLVER_ITERATIONS
    spec.option.ls_iterations = SOLVER_LS_ITERATIONS
    spec.option.tolerance = 1e-8
    spec.option.ls_tolerance = 0.01
    spec.option.ccd_iterations = 50
    spec.option.impratio = 1.0
    spec.option.gravity = np.array([0.0, 0.0, -9.81])


def _apply_collision_policy(spec: mujoco.MjSpec) -> None:
    for geom in spec.geoms:
        if re.fullmatch(COLLISION_GEOM_PATTERN, geom.name or ""):
            foot = re.match(FOOT_GEOM_PATTERN, geom.name) is not None
            geom.contype = 1
            geom.conaffinity = 1
            geom.condim = 3 if foot else 1
            geom.priority = 1 if foot else 0
            if foot:
                geom.friction[0] = FOOT_FRICTION
        else:
            geom.contype = 0
            geom.conaffinity = 0


def _add_joint_actuators(spec: mujoco.MjSpec) -> None:
    for i, name in enumerate(JOINT_NAMES):
        add_position_actuator(spec, name, name, KP[i], KD[i], EFFORT_LIMIT[i])
        spec.joint(name).armature = float(ARMATURE[i])


def _add_floor(spec: mujoco.MjSpec, textured: bool) -> None:
    if textured:
        spec.add_texture(
            name="floor_checker",
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
            mark=mujoco.mjtMark.mjMARK_EDGE,
            rgb1=[0.2, 0.3, 0.4],
            rgb2=[0.1, 0.2, 0.3],
            markrgb=[0.8, 0.8, 0.8],
            width=300,
            height=300,
        )
        mat = spec.add_material(name="floor_material", texrepeat=[4.0, 4.0], texuniform=True, reflectance=0.0)
        mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "floor_checker"
        spec.add_texture(
            name="sky",
            type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
            rgb1=[0.55, 0.7, 0.85],
            rgb2=[0.05, 0.08, 0.12],
            width=64,
            height=64,
        )
    floor = spec.worldbody.add_geom(name=FLOOR_GEOM_NAME, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.01])
    if textured:
        floor.material = "floor_material"
    spec.worldbody.add_light(name="sun", pos=[0.0, 0.0, 1.5], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, castshadow=False)


def _add_imu_orientation(spec: mujoco.MjSpec) -> None:
    spec.add_sensor(
        name=IMU_QUAT_SENSOR,
        type=mujoco.mjtSensor.mjSENS_FRAMEQUAT,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname=PELVIS_IMU_SITE,
    )


def _add_head(spec: mujoco.MjSpec) -> None:
    """Yaw joint on top of the torso, pitch joint above it, the D455 at the front of the pitch link."""
    torso = spec.body(ANCHOR_BODY)
    yaw_body = torso.add_body(name="head_yaw_link", pos=[0.04, 0.0, 0.46])
    yaw_body.mass = H.HEAD_LINK_MASS[0]
    yaw_body.inertia = [2e-5, 2e-5, 2e-5]
    yaw_body.explicitinertial = True
    yaw_body.add_joint(name=H.HEAD_JOINT_NAMES[0], axis=[0, 0, 1], range=[H.HEAD_LOWER[0], H.HEAD_UPPER[0]], limited=mujoco.mjtLimited.mjLIMITED_TRUE)
    yaw_body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.02, 0.015, 0], rgba=[0.15, 0.15, 0.15, 1], contype=0, conaffinity=0, group=2, density=0)
    pitch_body = yaw_body.add_body(name="head_pitch_link", pos=[0.0, 0.0, 0.035])
    pitch_body.mass = H.HEAD_LINK_MASS[1]
    pitch_body.inertia = [1.5e-4, 3e-5, 1.5e-4]
    pitch_body.explicitinertial = True
    # Axis -y: positive pitch looks up, -90 deg looks straight down.
    pitch_body.add_joint(name=H.HEAD_JOINT_NAMES[1], axis=[0, -1, 0], range=[H.HEAD_LOWER[1], H.HEAD_UPPER[1]], limited=mujoco.mjtLimited.mjLIMITED_TRUE)
    # RealSense D455 body: 124 x 26 x 29 mm.
    pitch_body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0.02, 0, 0], size=[0.013, 0.062, 0.0145], rgba=[0.1, 0.1, 0.12, 1], contype=0, conaffinity=0, group=2, density=0)
    pitch_body.add_camera(
        name=H.HEAD_CAMERA_NAME,
        pos=[0.034, 0.0, 0.0],
        xyaxes=[0, -1, 0, 0, 0, 1],  # looks along +x of the link, image up = +z
        fovy=H.HEAD_CAMERA_FOVY_DEG,
    )
    for joint in H.HEAD_JOINT_NAMES:
        add_position_actuator(spec, HEAD_ACTUATOR_PREFIX + joint.removeprefix("head_"), joint, H.HEAD_KP, H.HEAD_KD, H.HEAD_EFFORT_LIMIT)
        spec.joint(joint).armature = H.HEAD_ARMATURE


def _add_default_keyframe(spec: mujoco.MjSpec, with_head: bool) -> None:
    qpos = [0.0, 0.0, DEFAULT_ROOT_HEIGHT, 1.0, 0.0, 0.0, 0.0, *DEFAULT_JOINT_POS.tolist()]
    ctrl = DEFAULT_JOINT_POS.tolist()
    if with_head:
        qpos += H.HEAD_DEFAULT.tolist()
        ctrl += H.HEAD_DEFAULT.tolist()
    spec.add_key(name="default", qpos=qpos, ctrl=ctrl)


def _add_default_keyframe_by_name(spec: mujoco.MjSpec, with_head: bool, with_hands: bool) -> None:
    """The default keyframe of a scene whose qpos interleaves other joints with the robot's (hands, objects)."""
    m = spec.compile()
    qpos, ctrl = m.qpos0.copy(), np.zeros(m.nu)
    root = int(m.joint(ROOT_JOINT_NAME).qposadr[0])
    qpos[root : root + 7] = [0.0, 0.0, DEFAULT_ROOT_HEIGHT, 1.0, 0.0, 0.0, 0.0]
    named = list(zip(JOINT_NAMES, JOINT_NAMES, DEFAULT_JOINT_POS))
    if with_head:
        named += [(j, HEAD_ACTUATOR_PREFIX + j.removeprefix("head_"), v) for j, v in zip(H.HEAD_JOINT_NAMES, H.HEAD_DEFAULT)]
    if with_hands:
        named += list(zip(HAND_ACTUATED_JOINTS, HAND_JOINT_NAMES, closure_to_angle(HAND_DEFAULT)))
    for joint, actuator, value in named:
        qpos[m.joint(joint).qposadr[0]] = value
        ctrl[m.actuator(actuator).id] = value
    spec.add_key(name="default", qpos=qpos.tolist(), ctrl=ctrl.tolist())


def _decimate_visual_meshes(spec: mujoco.MjSpec, keep_fraction: float) -> None:
    """Replace each STL by a decimated copy (visual only: the G1's meshes carry no mass and no contacts)."""
    mesh_dir = g1_mjcf_path().parent / (spec.meshdir or "")
    for mesh in spec.meshes:
        if not mesh.file:
            continue
        vertices, faces = decimated_mesh(mesh_dir / mesh.file, keep_fraction)
        mesh.file = ""
        mesh.uservert = vertices.reshape(-1).tolist()
        mesh.userface = faces.reshape(-1).tolist()


def _set_visual(spec: mujoco.MjSpec, options: SceneOptions) -> None:
    """Cheap offscreen rendering: no shadows, no multisampling, no reflections (~30 frames/s at 480x640 on one CPU core)."""
    spec.visual.quality.shadowsize = 0
    spec.visual.quality.offsamples = 0
    spec.visual.global_.offwidth = max(options.offscreen_width, 1280)
    spec.visual.global_.offheight = max(options.offscreen_height, 720)
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.6, 0.6, 0.6]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    spec.visual.map.znear = 0.01

