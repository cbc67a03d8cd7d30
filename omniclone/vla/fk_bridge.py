"""Joint-space action plans -> the tracker's future reference frames, by forward kinematics of the G1.

A plan step is a whole-body command (joint angles, hands, pelvis orientation, head; optionally a
pelvis height and a planar velocity). The tracker wants full reference frames: a root pose, body-link
poses and velocities. This bridge supplies what the command leaves out:

- root height: the commanded `base.height` when present, else the height that puts the lower
  foot on the floor (its ankle at the sole height the MJCF gives a flat foot) — a crouch in joint
  space lowers the pelvis instead of lifting the feet;
- root x, y: where the robot is when the plan starts, moved on by `base.vx`, `base.vy` (heading
  frame) when commanded; the heading turns by `base.vyaw` when the plan does not command the pelvis
  orientation itself;
- body poses: forward kinematics of the MJCF (MuJoCo's `mj_kinematics`, one configuration at a
  time: ~20 us each, where the batched numpy FK pays its per-call overhead for a batch this small;
  the two agree to 1e-15 m);
- velocities: central finite differences along the plan, continuing from the frame in force
  just before it (joint, root and body-link velocities, world frame).
"""

from __future__ import annotations

import re

import mujoco
import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.bodies import BODY_NAMES, FEET, FOOT_GEOM_PATTERN, body_indices
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT, JOINT_NAMES, ROOT_JOINT_NAME
from omniclone.embodiment.timing import POLICY_DT
from omniclone.motion.frame import ReferenceFrame
from omniclone.embodiment.frame_kinematics import FrameKinematics
from omniclone.vla.action_space import BASE_HEIGHT, BASE_VELOCITY, HANDS, HEAD, JOINTS, PLAN_DIM, WAIST_QUAT


def central_difference(x: np.ndarray, dt: float) -> np.ndarray:
    """d/dt along axis 0 for samples dt apart: central inside, one-sided at the ends (numpy's gradient, without its overhead)."""
    out = np.empty_like(x)
    if len(x) < 2:
        out[:] = 0.0
        return out
    out[1:-1] = (x[2:] - x[:-2]) / (2.0 * dt)
    out[0] = (x[1] - x[0]) / dt
    out[-1] = (x[-1] - x[-2]) / dt
    return out


def sole_height(kinematics: FrameKinematics) -> float:
    """Height of the ankle-roll link origin above the lowest point of its foot's collision capsules, foot flat."""
    model, data = kinematics.model, kinematics.data
    kinematics.body_poses(np.array([0.0, 0.0, DEFAULT_ROOT_HEIGHT]), np.array([1.0, 0.0, 0.0, 0.0]), DEFAULT_JOINT_POS)
    pattern = re.compile(FOOT_GEOM_PATTERN)
    bottoms = [
        data.geom_xpos[g, 2] - model.geom_size[g, 0]  # capsules and spheres: centre minus radius
        for g in range(model.ngeom)
        if pattern.match(model.geom(g).name or "")
    ]
    if not bottoms:
        raise ValueError(f"G1 model: no foot collision geoms match {FOOT_GEOM_PATTERN!r}")
    ankles = data.xpos[[model.body(name).id for name in FEET], 2]
    return float(np.mean(ankles) - min(bottoms))


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """A slice when the indices are consecutive (basic indexing is several times cheaper)."""
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices


class FKBridge:
    """Turns plan vectors (L, PLAN_DIM) into L `ReferenceFrame`s for consecutive control ticks."""

    def __init__(self, dt: float = POLICY_DT) -> None:
        self.dt = float(dt)
        self.kinematics = FrameKinematics()  # this bridge's own MjData: use it from one thread
        self.sole_height = sole_height(self.kinematics)
        self._feet = body_indices(FEET)
        model = self.kinematics.model
        root = int(model.joint(ROOT_JOINT_NAME).qposadr[0])
        self._root_quat = slice(root + 3, root + 7)
        self._joint_adr = _as_slice(np.array([model.joint(n).qposadr[0] for n in JOINT_NAMES]))
        self._body_ids = _as_slice(np.array([model.body(n).id for n in BODY_NAMES]))

    def _fk(self, quats: np.ndarray, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(L, 30, 3) link positions relative to a root at the origin, (L, 30, 4) orientations."""
        model, data = self.kinematics.model, self.kinematics.data
        qpos = data.qpos
        qpos[self._root_quat.start - 3 : self._root_quat.start] = 0.0
        L = len(joints)
        pos, quat = np.empty((L, len(BODY_NAMES), 3)), np.empty((L, len(BODY_NAMES), 4))
        for j in range(L):
            qpos[self._root_quat] = quats[j]
            qpos[self._joint_adr] = joints[j]
            mujoco.mj_kinematics(model, data)
            pos[j] = data.xpos[self._body_ids]
            quat[j] = data.xquat[self._body_ids]
        return pos, quat

    def root_positions(self, plan: np.ndarray, quats: np.ndarray, rel_body_pos: np.ndarray, anchor_xy: np.ndarray) -> np.ndarray:
        """(L, 3) root positions: xy from the anchor and the base velocity, z from base height or foot contact."""
        L = len(plan)
        root = np.zeros((L, 3))
        velocity = plan[:, BASE_VELOCITY]
        if np.isfinite(velocity).all():
            heading = rot.quat_yaw(quats)
            c, s = np.cos(heading), np.sin(heading)
            world_v = np.stack([c * velocity[:, 0] - s * velocity[:, 1], s * velocity[:, 0] + c * velocity[:, 1]], axis=1)
            root[1:, :2] = np.cumsum(world_v[:-1], axis=0) * self.dt
        root[:, :2] += np.asarray(anchor_xy, dtype=np.float64)[:2]
        height = plan[:, BASE_HEIGHT]
        contact = self.sole_height - rel_body_pos[:, self._feet, 2].min(axis=1)
        root[:, 2] = np.where(np.isfinite(height), height, contact)
        return root

    def heading_integrated(self, plan: np.ndarray) -> np.ndarray:
        """The plan with its pelvis heading turned by the integrated `base.vyaw` (for plans that command no orientation)."""
        yaw_rate = plan[:, BASE_VELOCITY][:, 2]
        if not np.isfinite(yaw_rate).all():
            return plan
        out = plan.copy()
        turn = np.concatenate([[0.0], np.cumsum(yaw_rate[:-1]) * self.dt])
        out[:, WAIST_QUAT] = rot.quat_canonical(rot.quat_mul(rot.yaw_to_quat(turn), out[:, WAIST_QUAT]))
        return out

    def references(
        self, plan: np.ndarray, start_time: float, anchor_xy: np.ndarray, previous: ReferenceFrame | None = None
    ) -> list[ReferenceFrame]:
        """Reference frames for ticks start_time, start_time + dt, ... (one per plan row), world frame."""
        plan = np.array(plan, dtype=np.float64)  # the frames keep views of it
        if plan.ndim != 2 or plan.shape[1] != PLAN_DIM or len(plan) == 0:
            raise ValueError(f"plan: expected shape (steps >= 1, {PLAN_DIM}), got {plan.shape}")
        L = len(plan)
        joints = plan[:, JOINTS]
        quats = rot.quat_canonical(rot.quat_normalize(plan[:, WAIST_QUAT]))
        rel_pos, body_quat = self._fk(quats, joints)
        root_pos = self.root_positions(plan, quats, rel_pos, anchor_xy)
        body_pos = rel_pos + root_pos[:, None, :]

        # Velocities by central differences, continuing from the frame in force before the plan. The
        # pelvis is body 0: its link velocities are the root's.
        lead = previous is not None and previous.body_pos is not None and previous.body_quat is not None
        if lead:
            joint_series = np.concatenate([np.asarray(previous.joint_pos, dtype=np.float64)[None], joints])
            pos_series = np.concatenate([np.asarray(previous.body_pos, dtype=np.float64)[None], body_pos])
            quat_series = np.concatenate([np.asarray(previous.body_quat, dtype=np.float64)[None], body_quat])
        else:
            joint_series, pos_series, quat_series = joints, body_pos, body_quat
        k = 1 if lead else 0
        joint_vel = central_difference(joint_series, self.dt)[k:]
        body_lin_vel = central_difference(pos_series, self.dt)[k:]
        body_ang_vel = rot.angular_velocity_world(quat_series, self.dt)[k:] if len(quat_series) > 1 else np.zeros((L, len(BODY_NAMES), 3))
        root_lin_vel, root_ang_vel = body_lin_vel[:, 0], body_ang_vel[:, 0]
        hands, head = plan[:, HANDS], plan[:, HEAD]
        for arr in (joints, quats, root_pos, body_pos, body_quat, joint_vel, root_lin_vel, root_ang_vel, body_lin_vel, body_ang_vel, hands, head):
            arr.setflags(write=False)  # frames share these arrays: nobody downstream may change a plan
        return [
            ReferenceFrame(
                time=start_time + j * self.dt,
                root_pos=root_pos[j],
                root_quat=quats[j],
                joint_pos=joints[j],
                joint_vel=joint_vel[j],
                root_lin_vel=root_lin_vel[j],
                root_ang_vel=root_ang_vel[j],
                body_pos=body_pos[j],
                body_quat=body_quat[j],
                body_lin_vel=body_lin_vel[j],
                body_ang_vel=body_ang_vel[j],
                head_pos=head[j],
                hand_pos=hands[j],
            )
            for j in range(L)
        ]


def at_rest(frame: ReferenceFrame, time: float) -> ReferenceFrame:
    """The same pose held still at `time` (what the tracker sees past the end of a plan)."""
    return ReferenceFrame(
        time=time,
        root_pos=frame.root_pos,
        root_quat=frame.root_quat,
        joint_pos=frame.joint_pos,
        joint_vel=np.zeros_like(frame.joint_vel),
        root_lin_vel=np.zeros(3),
        root_ang_vel=np.zeros(3),
        body_pos=frame.body_pos,
        body_quat=frame.body_quat,
        body_lin_vel=None if frame.body_lin_vel is None else np.zeros_like(frame.body_lin_vel),
        body_ang_vel=None if frame.body_ang_vel is None else np.zeros_like(frame.body_ang_vel),
        head_pos=frame.head_pos,
        hand_pos=frame.hand_pos,
    )
