"""`G1Sim`: the G1 in MuJoCo's C runtime, stepped with PD targets at the policy rate.

One `step` applies 29 joint targets (and optionally 2 head targets and 12 hand closures) and advances
`DECIMATION` physics steps of `PHYSICS_DT`; MuJoCo's position actuators compute
tau = clip(kp (q* - q) - kd qdot, +-effort) at every physics step, as in mjlab.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment import head as H
from omniclone.embodiment.actuation import MJLAB_ACTUATION, ActuationModel, configure_model
from omniclone.embodiment.bodies import BODY_NAMES, FEET
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT, JOINT_NAMES, ROOT_JOINT_NAME
from omniclone.embodiment.hand_model import HAND_ACTUATED_JOINTS
from omniclone.embodiment.hands import HAND_DEFAULT, HAND_JOINT_NAMES, angle_to_closure, closure_to_angle
from omniclone.embodiment.scene import FLOOR_GEOM_NAME, IMU_ACC_SENSOR, IMU_GYRO_SENSOR, IMU_QUAT_SENSOR, SceneOptions, build_g1_model
from omniclone.embodiment.state import RobotState
from omniclone.embodiment.task_layout import EMPTY_SCENE, TaskLayout, sample_layout
from omniclone.embodiment.task_scene import OBJECT_JOINT, apply_layout, task_of_model
from omniclone.motion.frame import ReferenceFrame


FALL_HEIGHT_M: float = 0.45  # a pelvis above this is up whatever touches the floor (standing pelvis 0.74-0.79 m)


@dataclass(frozen=True)
class G1SimConfig:
    """How the simulated G1 is built and stepped."""

    with_head: bool = True
    decimation: int | None = None  # physics steps per `step`; None: the actuation model's
    with_body_states: bool = True  # fill RobotState.body_* (privileged, cheap in simulation)
    actuation: ActuationModel | None = None  # PD gains, torque limits, time step, damping; None: the model as built (mjlab's)
    scene: str = EMPTY_SCENE  # SCENE_NAMES: "empty" or a task scene (furniture, cube, target)
    hands: bool | None = None  # physical fingers; None: on for task scenes, off for "empty"

    @property
    def scene_options(self) -> SceneOptions:
        return SceneOptions(with_head=self.with_head, scene=self.scene, hands=self.hands)

    @property
    def steps_per_control(self) -> int:
        return self.decimation if self.decimation is not None else (self.actuation or MJLAB_ACTUATION).decimation


class G1Sim:
    """The simulated G1: reset to a reference frame, step with PD targets, read `RobotState`, render cameras."""

    def __init__(self, config: G1SimConfig = G1SimConfig(), model: mujoco.MjModel | None = None) -> None:
        self.config = config
        self.model = model if model is not None else build_g1_model(config.scene_options)
        if config.actuation is not None:
            configure_model(self.model, config.actuation)
        self.actuation = config.actuation or MJLAB_ACTUATION
        self.decimation = config.steps_per_control
        self.data = mujoco.MjData(self.model)
        m = self.model
        root = m.joint(ROOT_JOINT_NAME)
        self._root_qpos = int(root.qposadr[0])
        self._root_qvel = int(root.dofadr[0])
        self._joint_qpos = np.array([m.joint(n).qposadr[0] for n in JOINT_NAMES])
        self._joint_qvel = np.array([m.joint(n).dofadr[0] for n in JOINT_NAMES])
        self._joint_ctrl = np.array([m.actuator(n).id for n in JOINT_NAMES])
        self._body_ids = np.array([m.body(n).id for n in BODY_NAMES])
        self._root_body = int(self._body_ids[0])
        self._floor_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM_NAME)
        self._feet = frozenset(m.body(n).id for n in FEET)
        # Index ranges as slices where the model lays them out contiguously (much cheaper than fancy indexing).
        self._jq = _as_slice(self._joint_qpos)
        self._jv = _as_slice(self._joint_qvel)
        self._jc = _as_slice(self._joint_ctrl)
        self._bodies = _as_slice(self._body_ids)
        self.has_head = config.with_head
        if self.has_head:
            self._head_qpos = np.array([m.joint(n).qposadr[0] for n in H.HEAD_JOINT_NAMES])
            self._head_qvel = np.array([m.joint(n).dofadr[0] for n in H.HEAD_JOINT_NAMES])
            self._head_ctrl = np.array([m.actuator("head_" + n.removeprefix("head_")).id for n in H.HEAD_JOINT_NAMES])
        self.has_hands = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, HAND_JOINT_NAMES[0]) >= 0
        if self.has_hands:
            self._hand_qpos = np.array([m.joint(n).qposadr[0] for n in HAND_ACTUATED_JOINTS])
            self._hand_ctrl = _as_slice(np.array([m.actuator(n).id for n in HAND_JOINT_NAMES]))
        self.task = task_of_model(m)  # None for the empty scene
        self.layout: TaskLayout | None = None
        if self.task is not None:
            j = m.joint(OBJECT_JOINT)
            self._obj_qpos, self._obj_qvel = int(j.qposadr[0]), int(j.dofadr[0])
        self._sensor = {
            name: slice(int(m.sensor(name).adr[0]), int(m.sensor(name).adr[0] + m.sensor(name).dim[0]))
            for name in (IMU_QUAT_SENSOR, IMU_GYRO_SENSOR, IMU_ACC_SENSOR)
        }
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self._stale = False
        self.reset()

    # -- time ---------------------------------------------------------------------------------------

    @property
    def physics_dt(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def control_dt(self) -> float:
        return self.physics_dt * self.decimation

    @property
    def time(self) -> float:
        return float(self.data.time)

    # -- reset and kinematic placement -----------------------------------------------------------------

    def reset(self, frame: ReferenceFrame | None = None, *, head: np.ndarray | None = None, layout: TaskLayout | None = None) -> RobotState:
        """Reset to a reference frame (root pose, joints, velocities) or to the default standing pose.

        In a task scene `layout` places furniture, cube and target (None: the task's seed-0 layout), and
        the hands open; in the empty scene `layout` must be None.
        """
        mujoco.mj_resetData(self.model, self.data)
        if self.task is not None:
            self.layout = layout if layout is not None else sample_layout(self.task, 0)
            apply_layout(self.model, self.data, self.layout)
        elif layout is not None:
            raise ValueError("a layout needs a task scene; this G1Sim was built for the empty scene")
        if self.has_hands:
            self.data.ctrl[self._hand_ctrl] = closure_to_angle(HAND_DEFAULT)
        if frame is None:
            self._write_pose(np.array([0.0, 0.0, DEFAULT_ROOT_HEIGHT]), np.array([1.0, 0, 0, 0]), DEFAULT_JOINT_POS)
            pd = DEFAULT_JOINT_POS
        else:
            self._write_pose(frame.root_pos, frame.root_quat, frame.joint_pos)
            qvel = self.data.qvel
            qvel[self._root_qvel : self._root_qvel + 3] = frame.root_lin_vel
            # MuJoCo's free joint takes angular velocity in the body frame.
            qvel[self._root_qvel + 3 : self._root_qvel + 6] = rot.quat_apply_inverse(
                rot.quat_normalize(np.asarray(frame.root_quat, dtype=np.float64)), frame.root_ang_vel
            )
            qvel[self._joint_qvel] = frame.joint_vel
            pd = frame.joint_pos
        self.data.ctrl[self._joint_ctrl] = pd
        if self.has_head:
            h = H.HEAD_DEFAULT if head is None else np.clip(head, H.HEAD_LOWER, H.HEAD_UPPER)
            self.data.qpos[self._head_qpos] = h
            self.data.ctrl[self._head_ctrl] = h
        mujoco.mj_forward(self.model, self.data)
        self._stale = False
        return self.state()

    def _write_pose(self, root_pos, root_quat, joint_pos) -> None:
        qpos = self.data.qpos
        qpos[self._root_qpos : self._root_qpos + 3] = root_pos
        qpos[self._root_qpos + 3 : self._root_qpos + 7] = rot.quat_normalize(np.asarray(root_quat, dtype=np.float64))
        qpos[self._joint_qpos] = joint_pos

    def set_kinematic(self, root_pos, root_quat, joint_pos, head: np.ndarray | None = None) -> None:
        """Place the robot at a pose without dynamics (kinematic playback, rendering a reference)."""
        self._write_pose(root_pos, root_quat, joint_pos)
        self.data.qvel[:] = 0.0
        if self.has_head and head is not None:
            self.data.qpos[self._head_qpos] = head
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)  # subtree centres of mass, which tracking cameras follow
        mujoco.mj_camlight(self.model, self.data)
        self._stale = False

    # -- stepping ------------------------------------------------------------------------------------

    def step(self, pd_targets: np.ndarray, head_targets: np.ndarray | None = None, hand_targets: np.ndarray | None = None) -> None:
        """Hold joint position targets (29,), head targets (2,) and hand closures (12,) for one control period."""
        self.data.ctrl[self._jc] = pd_targets
        if head_targets is not None and self.has_head:
            self.data.ctrl[self._head_ctrl] = np.clip(head_targets, H.HEAD_LOWER, H.HEAD_UPPER)
        if hand_targets is not None and self.has_hands:
            self.data.ctrl[self._hand_ctrl] = closure_to_angle(hand_targets)
        mujoco.mj_step(self.model, self.data, nstep=self.decimation)
        self._stale = True

    def _refresh(self) -> None:
        """Bring positions, velocities and sensors up to the integrated state (as mjlab does before observing).

        mj_step evaluates kinematics and sensors *before* integrating, so after it they lag qpos by one
        physics step. Recomputing the position and velocity stages costs a fraction of a step (no
        collision detection, no constraint solve); the accelerometer (acceleration stage) keeps that lag.
        """
        if not self._stale:
            return
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_camlight(m, d)
        mujoco.mj_sensorPos(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_sensorVel(m, d)
        self._stale = False

    # -- reading the state ---------------------------------------------------------------------------

    def state(self) -> RobotState:
        """The current `RobotState` (copies; safe to keep)."""
        self._refresh()
        d = self.data
        r0 = self._root_qpos
        v0 = self._root_qvel
        root_quat = d.qpos[r0 + 3 : r0 + 7].copy()
        bodies: dict[str, np.ndarray] = {}
        if self.config.with_body_states:
            ids = self._bodies
            xpos = d.xpos[ids].copy()
            lin, ang = body_velocities(d.cvel[ids], xpos, d.subtree_com[self._root_body])
            bodies = dict(body_pos=xpos, body_quat=d.xquat[ids].copy(), body_lin_vel=lin, body_ang_vel=ang)
        s = self._sensor
        root_ang_vel = np.empty(3)
        mujoco.mju_rotVecQuat(root_ang_vel, d.qvel[v0 + 3 : v0 + 6], root_quat)  # body-frame rate to world
        return RobotState(
            time=float(d.time),
            joint_pos=d.qpos[self._jq].copy(),
            joint_vel=d.qvel[self._jv].copy(),
            root_pos=d.qpos[r0 : r0 + 3].copy(),
            root_quat=root_quat,
            root_lin_vel=d.qvel[v0 : v0 + 3].copy(),
            root_ang_vel=root_ang_vel,
            imu_quat=d.sensordata[s[IMU_QUAT_SENSOR]].copy(),
            imu_gyro=d.sensordata[s[IMU_GYRO_SENSOR]].copy(),
            imu_acc=d.sensordata[s[IMU_ACC_SENSOR]].copy(),
            joint_torque=d.actuator_force[self._jc].copy(),
            head_pos=d.qpos[self._head_qpos].copy() if self.has_head else None,
            **bodies,
        )

    def fallen(self) -> bool:
        """Whether the robot is down: its pelvis below FALL_HEIGHT_M with a link other than the feet on the floor
        (after the last step). A squat, however deep, keeps only its soles there."""
        d = self.data
        if d.qpos[self._root_qpos + 2] >= FALL_HEIGHT_M or self._floor_geom < 0:
            return False
        m, floor = self.model, self._floor_geom
        for c in d.contact[: d.ncon]:
            other = c.geom2 if c.geom1 == floor else c.geom1 if c.geom2 == floor else -1
            if other < 0:
                continue
            body = int(m.geom_bodyid[other])
            if body not in self._feet and int(m.body_rootid[body]) == self._root_body:
                return True
        return False

    @property
    def pd_targets(self) -> np.ndarray:
        return self.data.ctrl[self._joint_ctrl].copy()

    def hand_closures(self) -> np.ndarray:
        """The 12 measured closures (HAND_JOINT_NAMES order) from the actuated finger and thumb joint angles."""
        if not self.has_hands:
            raise RuntimeError("this G1Sim has no physical hands (G1SimConfig.hands)")
        return angle_to_closure(self.data.qpos[self._hand_qpos])

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The task cube's centre position (3,) and orientation quaternion w x y z (4,), in the world frame."""
        a = self._task_qpos_adr()
        return self.data.qpos[a : a + 3].copy(), self.data.qpos[a + 3 : a + 7].copy()

    def object_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """The task cube's linear (world frame) and angular (body frame) velocity, (3,) each."""
        self._task_qpos_adr()
        v = self._obj_qvel
        return self.data.qvel[v : v + 3].copy(), self.data.qvel[v + 3 : v + 6].copy()

    def _task_qpos_adr(self) -> int:
        if self.task is None:
            raise RuntimeError("the empty scene has no task object (G1SimConfig.scene)")
        return self._obj_qpos

    # -- rendering -----------------------------------------------------------------------------------

    def render(self, camera: str = H.HEAD_CAMERA_NAME, height: int = H.HEAD_CAMERA_HEIGHT, width: int = H.HEAD_CAMERA_WIDTH) -> np.ndarray:
        """An RGB image (height, width, 3) uint8 from a named camera, rendered offscreen."""
        renderer = self._renderers.get((height, width))
        if renderer is None:
            renderer = mujoco.Renderer(self.model, height, width)
            self._renderers[(height, width)] = renderer
        self._refresh()
        renderer.update_scene(self.data, camera=camera)
        return renderer.render()

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()

    def __enter__(self) -> "G1Sim":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def body_velocities(cvel: np.ndarray, xpos: np.ndarray, root_com: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-frame linear and angular velocities (…, n, 3) of bodies at their origins, from MuJoCo's `cvel`.

    `cvel` (…, n, 6) is [angular, linear] about the root subtree's centre of mass `root_com` (…, 3);
    the linear part moves to each body origin `xpos` (…, n, 3): v = v_com + w x (xpos - com).
    """
    w = cvel[..., :3]
    r = xpos - root_com[..., None, :]
    return cvel[..., 3:] + np.cross(w, r), w.copy()


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """A slice equal to `indices` when they are consecutive, else the index array itself."""
    if len(indices) and np.all(np.diff(indices) == 1):
        return slice(int(indices[0]), int(indices[-1]) + 1)
    return indices
