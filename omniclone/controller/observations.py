"""Observation builders of the tracker: plain functions of the robot state and a reference window.

One implementation serves training (batched torch tensors inside the mjlab env), the MuJoCo
runtime and deployment (single numpy samples): every builder below is written with
`omniclone.controller.arraymath`, which accepts both. The observation is a short list of
*tokens*, one vector each, that the transformer projects separately:

Teacher (privileged, 4 tokens), everything in the robot's base (pelvis) frame:
  proprio    joint pos - default (29), joint vel (29), gravity (3), root angular velocity (3), last action (29)
  privileged key-body positions (3), orientations (6D), linear and angular velocities (3 + 3), each of the
             14 tracked links; root linear velocity (3) and root height (1)
  ref_joints reference joint pos - default and joint vel (58) for each future frame
  ref_bodies reference key-body positions (3) and orientations (6D) for each future frame, plus the current
             frame's key-body linear and angular velocities (14 x 6)
Student (deployable, 2 tokens):
  proprio    as the teacher's
  reference  for each future frame: key-body positions (3) and orientations (6D) in the heading frame of the
             reference's current root (origin on the floor below it), and the reference root linear velocity
             in that frame (3). Nothing here needs the robot's global position or per-link velocities.
  drift      (optional, `student_layout(drift=True)`) where the reference is relative to the robot: the
             reference's current root position minus the robot's, in the robot's heading frame (3), and the
             heading error as sin, cos (2). It needs the robot's estimated root pose (ground truth in
             simulation, odometry on hardware); without it a student drifts off a walking reference.

Future frames are taken at `future_offsets` policy steps ahead (default 0, 1, 2, 4, 8: the frame to
track now and up to 160 ms ahead, what a teleoperation FIFO buffer or a VLA chunk can offer; a live
source that cannot look ahead repeats its latest frame).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from omniclone.controller import arraymath as am
from omniclone.embodiment.bodies import TRACKED_BODIES, TRACKED_BODY_INDICES
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, NUM_JOINTS
from omniclone.embodiment.state import RobotState
from omniclone.embodiment.timing import POLICY_DT
from omniclone.motion.frame import ReferenceFrame

Array = am.Array

KEY_BODIES: tuple[str, ...] = TRACKED_BODIES
NUM_KEY_BODIES: int = len(KEY_BODIES)
DEFAULT_FUTURE_OFFSETS: tuple[int, ...] = (0, 1, 2, 4, 8)

PROPRIO_SIZE = 3 * NUM_JOINTS + 6
PRIVILEGED_SIZE = NUM_KEY_BODIES * 15 + 4
REF_JOINTS_PER_FRAME = 2 * NUM_JOINTS
REF_BODIES_PER_FRAME = NUM_KEY_BODIES * 9
STUDENT_REF_PER_FRAME = NUM_KEY_BODIES * 9 + 3
DRIFT_SIZE = 5


@dataclass
class RobotInputs:
    """What the builders read of the robot, batch-first (B, …); world frame unless stated."""

    joint_pos: Array  # (B, 29)
    joint_vel: Array  # (B, 29)
    root_quat: Array  # (B, 4) pelvis orientation, wxyz
    root_ang_vel_b: Array  # (B, 3) pelvis angular velocity in the pelvis frame (the IMU gyro)
    root_pos: Array | None = None  # (B, 3) privileged from here on
    root_lin_vel: Array | None = None  # (B, 3)
    body_pos: Array | None = None  # (B, 14, 3) key bodies
    body_quat: Array | None = None  # (B, 14, 4)
    body_lin_vel: Array | None = None  # (B, 14, 3)
    body_ang_vel: Array | None = None  # (B, 14, 3)


@dataclass
class ReferenceWindow:
    """The reference at the future offsets, batch-first (B, F, …); world frame."""

    joint_pos: Array  # (B, F, 29)
    joint_vel: Array  # (B, F, 29)
    root_pos: Array  # (B, F, 3)
    root_quat: Array  # (B, F, 4)
    root_lin_vel: Array  # (B, F, 3)
    body_pos: Array  # (B, F, 14, 3) key bodies
    body_quat: Array  # (B, F, 14, 4)
    body_lin_vel: Array | None = None  # (B, 14, 3) key bodies at the current frame (the teacher's `ref_bodies` token)
    body_ang_vel: Array | None = None  # (B, 14, 3)


@dataclass(frozen=True)
class ObservationLayout:
    """Names and sizes of the tokens of one observation, in order (what ONNX metadata records)."""

    kind: str  # "teacher" or "student"
    future_offsets: tuple[int, ...]
    tokens: tuple[tuple[str, int], ...]

    @property
    def size(self) -> int:
        return sum(n for _, n in self.tokens)

    @property
    def token_sizes(self) -> tuple[int, ...]:
        return tuple(n for _, n in self.tokens)

    @property
    def horizon(self) -> int:
        return max(self.future_offsets)

    @property
    def reads_body_velocity(self) -> bool:
        """Whether a token reads the reference's current key-body velocities (the teacher's `ref_bodies`)."""
        return any(name == "ref_bodies" for name, _ in self.tokens)


def teacher_layout(future_offsets: tuple[int, ...] = DEFAULT_FUTURE_OFFSETS) -> ObservationLayout:
    f = len(future_offsets)
    return ObservationLayout(
        "teacher",
        tuple(future_offsets),
        (
            ("proprio", PROPRIO_SIZE),
            ("privileged", PRIVILEGED_SIZE),
            ("ref_joints", f * REF_JOINTS_PER_FRAME),
            ("ref_bodies", f * REF_BODIES_PER_FRAME + NUM_KEY_BODIES * 6),
        ),
    )


def student_layout(future_offsets: tuple[int, ...] = DEFAULT_FUTURE_OFFSETS, drift: bool = False) -> ObservationLayout:
    f = len(future_offsets)
    tokens = (("proprio", PROPRIO_SIZE), ("reference", f * STUDENT_REF_PER_FRAME)) + ((("drift", DRIFT_SIZE),) if drift else ())
    return ObservationLayout("student", tuple(future_offsets), tokens)


def layout_for(kind: str, future_offsets: tuple[int, ...] = DEFAULT_FUTURE_OFFSETS, drift: bool = False) -> ObservationLayout:
    if kind == "teacher":
        return teacher_layout(future_offsets)
    if kind == "student":
        return student_layout(future_offsets, drift)
    raise ValueError(f"observation kind must be 'teacher' or 'student', got {kind!r}")


def _like(x: Array, value: np.ndarray) -> Array:
    """A constant as the same kind of array (and dtype/device) as x."""
    if am.is_torch(x):
        import torch

        return torch.as_tensor(np.array(value), dtype=x.dtype, device=x.device)
    return np.asarray(value, dtype=x.dtype)


# -- tokens ------------------------------------------------------------------------------------------


def proprio_token(robot: RobotInputs, last_action: Array) -> Array:
    """(B, 93): joint pos - default, joint vel, gravity and angular velocity in the pelvis frame, last action."""
    q_rel = robot.joint_pos - _like(robot.joint_pos, DEFAULT_JOINT_POS)
    gravity = am.gravity_in_frame(robot.root_quat)
    return am.cat([q_rel, robot.joint_vel, gravity, robot.root_ang_vel_b, last_action])


def privileged_token(robot: RobotInputs) -> Array:
    """(B, 214): the key bodies' poses and velocities in the pelvis frame, root velocity and height."""
    q = robot.root_quat[:, None, :]
    pos = am.quat_apply_inverse(q, robot.body_pos - robot.root_pos[:, None, :])
    ori = am.quat_to_6d(am.quat_mul(am.quat_conj(q), robot.body_quat))
    lin = am.quat_apply_inverse(q, robot.body_lin_vel)
    ang = am.quat_apply_inverse(q, robot.body_ang_vel)
    per_body = am.flatten_from(am.cat([pos, ori, lin, ang]), -2)
    root_lin = am.quat_apply_inverse(robot.root_quat, robot.root_lin_vel)
    return am.cat([per_body, root_lin, robot.root_pos[:, 2:3]])


def reference_joint_token(ref: ReferenceWindow) -> Array:
    """(B, F*58): reference joint positions (minus the default pose) and velocities at each future frame."""
    q_rel = ref.joint_pos - _like(ref.joint_pos, DEFAULT_JOINT_POS)
    return am.flatten_from(am.cat([q_rel, ref.joint_vel]), -2)


def reference_body_token(robot: RobotInputs, ref: ReferenceWindow) -> Array:
    """(B, F*126 + 84): reference key-body poses relative to the robot's pelvis, current key-body velocities."""
    q = robot.root_quat[:, None, None, :]
    pos = am.quat_apply_inverse(q, ref.body_pos - robot.root_pos[:, None, None, :])
    ori = am.quat_to_6d(am.quat_mul(am.quat_conj(q), ref.body_quat))
    poses = am.flatten_from(am.cat([pos, ori]), -3)
    qb = robot.root_quat[:, None, :]
    vel = am.cat([am.quat_apply_inverse(qb, ref.body_lin_vel), am.quat_apply_inverse(qb, ref.body_ang_vel)])
    return am.cat([poses, am.flatten_from(vel, -2)])


def student_reference_token(ref: ReferenceWindow) -> Array:
    """(B, F*129): reference key-body poses and root velocity in the heading frame of the reference's current root."""
    to_heading = am.heading_inverse_matrix(*am.heading_cos_sin(ref.root_quat[:, 0]))  # (B, 3, 3)
    root0 = ref.root_pos[:, 0]
    origin = am.stack([root0[..., 0], root0[..., 1], root0[..., 2] * 0.0])  # on the floor below the root
    m = to_heading[:, None, None]
    pos = am.matvec(m, ref.body_pos - origin[:, None, None, :])
    columns = am.quat_to_6d(ref.body_quat).reshape(tuple(ref.body_quat.shape[:-1]) + (3, 2))  # R[:, :2] of each link
    ori = am.matmul(m, columns).reshape(tuple(ref.body_quat.shape[:-1]) + (6,))
    per_frame = am.flatten_from(am.cat([pos, ori]), -2)  # (B, F, 126)
    vel = am.matvec(to_heading[:, None], ref.root_lin_vel)  # (B, F, 3)
    return am.flatten_from(am.cat([per_frame, vel]), -2)


def drift_token(robot: RobotInputs, ref: ReferenceWindow) -> Array:
    """(B, 5): the reference's current root relative to the robot's root in the robot's heading frame, heading error (sin, cos)."""
    c, s = am.heading_cos_sin(robot.root_quat)
    offset = am.matvec(am.heading_inverse_matrix(c, s), ref.root_pos[:, 0] - robot.root_pos)
    cr, sr = am.heading_cos_sin(ref.root_quat[:, 0])
    return am.cat([offset, am.stack([sr * c - cr * s, cr * c + sr * s])])  # sin, cos of (reference - robot) heading


_TOKENS = {
    "proprio": lambda robot, ref, last: proprio_token(robot, last),
    "privileged": lambda robot, ref, last: privileged_token(robot),
    "ref_joints": lambda robot, ref, last: reference_joint_token(ref),
    "ref_bodies": lambda robot, ref, last: reference_body_token(robot, ref),
    "reference": lambda robot, ref, last: student_reference_token(ref),
    "drift": lambda robot, ref, last: drift_token(robot, ref),
}


def tokens_for(layout: ObservationLayout, robot: RobotInputs, ref: ReferenceWindow, last_action: Array) -> list[Array]:
    """The layout's tokens, in its order."""
    unknown = [name for name, _ in layout.tokens if name not in _TOKENS]
    if unknown:
        raise ValueError(f"observation tokens {unknown} are not known (known: {sorted(_TOKENS)})")
    return [_TOKENS[name](robot, ref, last_action) for name, _ in layout.tokens]


def build_observation(layout: ObservationLayout, robot: RobotInputs, ref: ReferenceWindow, last_action: Array) -> Array:
    """The flat observation vector (B, layout.size), tokens concatenated in layout order."""
    return am.cat(tokens_for(layout, robot, ref, last_action))


# -- numpy inputs from the runtime types ----------------------------------------------------------------


def robot_inputs_from_state(state: RobotState, privileged: bool) -> RobotInputs:
    """A batch of one from a `RobotState` (the privileged fields need the state's body arrays)."""
    inputs = RobotInputs(
        joint_pos=np.asarray(state.joint_pos, dtype=np.float64)[None],
        joint_vel=np.asarray(state.joint_vel, dtype=np.float64)[None],
        root_quat=np.asarray(state.root_quat, dtype=np.float64)[None],
        root_ang_vel_b=np.asarray(state.imu_gyro, dtype=np.float64)[None],
        root_pos=np.asarray(state.root_pos, dtype=np.float64)[None],
    )
    if privileged:
        if state.body_pos is None or state.body_lin_vel is None:
            raise ValueError("the teacher observation needs RobotState.body_* (privileged link states)")
        idx = TRACKED_BODY_INDICES
        inputs.root_lin_vel = np.asarray(state.root_lin_vel, dtype=np.float64)[None]
        inputs.body_pos = state.body_pos[idx][None]
        inputs.body_quat = state.body_quat[idx][None]
        inputs.body_lin_vel = state.body_lin_vel[idx][None]
        inputs.body_ang_vel = state.body_ang_vel[idx][None]
    return inputs


SMALL_FK_BATCH = 16  # up to this many distinct frames, MuJoCo's per-frame FK beats one batched numpy FK call


def complete_bodies(frames: list[ReferenceFrame]) -> list[ReferenceFrame]:
    """The frames with link poses: those a source sent without are completed by FK (new objects).

    A frame repeated in the list (a held command fills a whole window) is solved once. A 50 Hz loop
    usually meets one new frame per tick: MuJoCo's kinematics does it in ~15 us, where the batched
    numpy FK costs ~1.1 ms per call; long lists go to the batched FK.
    """
    from dataclasses import replace

    distinct: dict[int, ReferenceFrame] = {}
    for f in frames:
        if f.body_pos is None or f.body_quat is None:
            distinct.setdefault(id(f), f)
    if not distinct:
        return list(frames)
    todo = list(distinct.values())
    if len(todo) <= SMALL_FK_BATCH:
        from omniclone.embodiment.frame_kinematics import thread_frame_kinematics

        kin = thread_frame_kinematics()
        poses = [kin.body_poses(f.root_pos, f.root_quat, f.joint_pos) for f in todo]
    else:
        from omniclone.embodiment.kinematics import g1_kinematics

        pos, quat = g1_kinematics().fk(np.stack([f.root_pos for f in todo]), np.stack([f.root_quat for f in todo]), np.stack([f.joint_pos for f in todo]))
        poses = list(zip(pos, quat))
    done = {id(f): replace(f, body_pos=p, body_quat=q) for f, (p, q) in zip(todo, poses)}
    return [done.get(id(f), f) for f in frames]


# One completed frame's fields that a window reads, packed into one float64 vector (name, size) in this order:
# a controller packs each frame once (a window slides by one frame per step) and a window is one stack.
PACKED_FIELDS: tuple[tuple[str, int], ...] = (
    ("joint_pos", NUM_JOINTS), ("joint_vel", NUM_JOINTS), ("root_pos", 3), ("root_quat", 4), ("root_lin_vel", 3),
    ("body_pos", NUM_KEY_BODIES * 3), ("body_quat", NUM_KEY_BODIES * 4),
)
_PACKED_SLICES: dict[str, slice] = {}
_offset = 0
for _name, _size in PACKED_FIELDS:
    _PACKED_SLICES[_name] = slice(_offset, _offset + _size)
    _offset += _size
PACKED_SIZE = _offset


def pack_frame(frame: ReferenceFrame) -> np.ndarray:
    """(PACKED_SIZE,) the window's fields of one frame with link poses (key bodies only)."""
    idx = TRACKED_BODY_INDICES
    return np.concatenate([
        np.asarray(frame.joint_pos, dtype=np.float64), np.asarray(frame.joint_vel, dtype=np.float64),
        np.asarray(frame.root_pos, dtype=np.float64), np.asarray(frame.root_quat, dtype=np.float64),
        np.asarray(frame.root_lin_vel, dtype=np.float64),
        np.asarray(frame.body_pos, dtype=np.float64)[idx].ravel(), np.asarray(frame.body_quat, dtype=np.float64)[idx].ravel(),
    ])


def reference_window(
    reference: list[ReferenceFrame], future_offsets: tuple[int, ...], body_velocity: bool = True,
    pack: Callable[[ReferenceFrame], np.ndarray] = pack_frame,
) -> ReferenceWindow:
    """A batch of one from a controller's reference list ([0] now, [k] k steps ahead; short lists repeat their last frame).

    `body_velocity=False` leaves out the current key-body velocities (only the teacher's `ref_bodies` reads them).
    `pack` turns a frame with link poses into its packed vector (a controller passes one that caches it per frame)."""
    if not reference:
        raise ValueError("the reference window is empty: at least the current frame is needed")
    picks = sorted({min(k, len(reference) - 1) for k in (*future_offsets, 0, 1)})
    completed = dict(zip(picks, complete_bodies([reference[i] for i in picks])))
    packed = np.stack([pack(completed[min(k, len(reference) - 1)]) for k in future_offsets])[None]  # (1, F, PACKED_SIZE)
    fields = {name: packed[..., sl] for name, sl in _PACKED_SLICES.items()}
    shape = packed.shape[:2] + (NUM_KEY_BODIES,)
    lin = ang = None
    if body_velocity:
        idx = TRACKED_BODY_INDICES
        now = completed[0]
        if now.body_lin_vel is not None and now.body_ang_vel is not None:
            lin, ang = np.asarray(now.body_lin_vel)[idx][None], np.asarray(now.body_ang_vel)[idx][None]
        else:
            lin, ang = (v[None] for v in _finite_difference_body_velocity(now, completed.get(1), idx))
    return ReferenceWindow(
        joint_pos=fields["joint_pos"], joint_vel=fields["joint_vel"], root_pos=fields["root_pos"],
        root_quat=fields["root_quat"], root_lin_vel=fields["root_lin_vel"],
        body_pos=fields["body_pos"].reshape(shape + (3,)), body_quat=fields["body_quat"].reshape(shape + (4,)),
        body_lin_vel=lin, body_ang_vel=ang,
    )


def _finite_difference_body_velocity(now: ReferenceFrame, nxt: ReferenceFrame | None, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Key-body velocities from the current and next frame (zero when only one frame is known)."""
    from omniclone import rotations as rot

    if nxt is None or nxt is now:
        return np.zeros((len(idx), 3)), np.zeros((len(idx), 3))
    lin = (np.asarray(nxt.body_pos)[idx] - np.asarray(now.body_pos)[idx]) / POLICY_DT
    ang = rot.quat_to_axis_angle(rot.quat_mul(np.asarray(nxt.body_quat)[idx], rot.quat_conj(np.asarray(now.body_quat)[idx]))) / POLICY_DT
    return lin, ang


def observation_from_state(
    layout: ObservationLayout, state: RobotState, reference: list[ReferenceFrame], last_action: np.ndarray,
    pack: Callable[[ReferenceFrame], np.ndarray] = pack_frame,
) -> np.ndarray:
    """The observation (layout.size,) float32 of one robot state, as the ONNX policy takes it (`pack`: `reference_window`)."""
    robot = robot_inputs_from_state(state, privileged=layout.kind == "teacher")
    ref = reference_window(reference, layout.future_offsets, body_velocity=layout.reads_body_velocity, pack=pack)
    obs = build_observation(layout, robot, ref, np.asarray(last_action, dtype=np.float64)[None])
    return obs[0].astype(np.float32)
