"""Differential inverse kinematics of the G1 on Pinocchio, with joint position and velocity limits.

Each iteration solves a small box-constrained least-squares problem for the configuration
displacement dq (free-flyer root 6 + 29 joints):

    minimise  sum_i w_i |J_i dq - e_i|^2 + w_post |dq_j - (q_post - q)_j|^2 + lambda |dq|^2
    subject to  joint limits  lo - q <= dq_j <= hi - q,  and  |dq_j| <= v_max dt

where e_i is a frame task's position error (world) or orientation error (log map, world). Warm
started from the previous solution, one or two iterations per streamed frame are enough.
It serves retargeting (human -> G1), procedural motion generation and the VLA FK bridge.

Per iteration the frame Jacobians come from Pinocchio; the task links' poses from one MuJoCo forward
kinematics of the same MJCF (`LinkPoses`: one call, where Pinocchio's frames are read one Python call at a
time), and the QP's linear systems from Eigen's Cholesky (eigenpy). A streamed frame is a few hundred numpy
and binding calls on arrays of 35 or fewer: their count, not their arithmetic, is the cost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import eigenpy as _eigenpy  # Pinocchio's Python bindings depend on it: present wherever `pinocchio` imports
import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.bodies import BODY_INDEX
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT, VELOCITY_LIMIT, joint_limits
from omniclone.embodiment.kinematics import g1_kinematics
from omniclone.retarget.link_poses import LinkPoses


@dataclass
class FrameTask:
    """Drive a link or site frame to a world position and/or orientation (w x y z quaternion or 3x3 rotation matrix)."""

    frame: str
    position: np.ndarray | None = None
    orientation: np.ndarray | None = None
    position_weight: float = 1.0
    orientation_weight: float = 0.1
    # SDK indices of the joints this task may move (the root never then); None: the root and every joint.
    # A hand task given only its arm's joints cannot trade the pelvis height or the legs for reach.
    joints: tuple[int, ...] | None = None


@dataclass(frozen=True)
class _Layout:
    """Tasks laid out as least-squares rows: which rows of the stacked 6-row frame Jacobians, in which order.

    Rows come in 3-row error blocks, the position targets' (task order), then the orientation targets'."""

    frame_ids: list[int]  # each frame once, however many tasks drive it
    rows: np.ndarray  # into the (6 * frames) stacked Jacobian rows
    block_of_row: np.ndarray  # the 3-row error block (one per position or orientation target) of each row
    limit: np.ndarray  # per error block, m or rad
    limit_squared: np.ndarray  # the same, squared (compared with squared error norms)
    pos_frames: np.ndarray  # index into frame_ids of each position target
    rot_frames: np.ndarray  # likewise for each orientation target
    # the MuJoCo body (row of `LinkPoses.positions`) of each position / orientation target, where every task frame
    # is a link: their poses then come from one MuJoCo forward kinematics; None: from Pinocchio's frames
    link_rows: tuple[np.ndarray, np.ndarray] | None
    column_mask: np.ndarray | None  # (rows, nv) 0 where a task may not move a velocity column; None: no task restricted
    # with link_rows, the rows' Jacobian is `world_map @ data.J` (Pinocchio's world-frame joint Jacobian, 6 x nv) times
    # `world_mask`: a position row takes the linear row less its frame's position crossed with the angular rows (set
    # per iteration in world_map's last 3 columns), an orientation row the angular row, each only in the columns of
    # its frame's supporting joints (and of the task's joints): getFrameJacobian's LOCAL_WORLD_ALIGNED rows in one product
    world_map: np.ndarray | None  # (rows, 6)
    world_mask: np.ndarray | None  # (rows, nv)


@dataclass
class _Rows:
    """One solve's tasks: their layout, and this call's row weights and targets."""

    layout: _Layout
    sqrt_weight: np.ndarray  # per row
    pos_targets: np.ndarray  # (n_pos, 3)
    rot_targets: np.ndarray  # (n_rot, 3, 3)


@dataclass
class IKState:
    """A G1 configuration: root pose (world) and 29 joints in SDK order."""

    root_pos: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, DEFAULT_ROOT_HEIGHT]))
    root_quat: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    joint_pos: np.ndarray = field(default_factory=lambda: DEFAULT_JOINT_POS.copy())

    def copy(self) -> "IKState":
        return IKState(self.root_pos.copy(), self.root_quat.copy(), self.joint_pos.copy())


@dataclass(frozen=True)
class IKConfig:
    damping: float = 1e-6  # lambda: keeps the step finite near singularities
    posture_weight: float = 1e-4  # pulls unconstrained joints towards the posture (default pose unless given)
    limit_margin: float = 0.0  # rad kept clear of each joint limit
    velocity_limit_scale: float = 1.0  # x the motors' velocity limits; None-like inf disables
    max_joint_speed: float = float("inf")  # rad/s every joint is held to as well (below the motors' limits where lower)
    root_step_limit: float = 0.5  # m / rad per iteration, guards the root against wild first steps
    max_position_error: float = 0.15  # m; larger errors are shortened so Gauss-Newton steps stay in the linear range
    max_orientation_error: float = 0.5  # rad, likewise


class G1IK:
    """IK solver for the G1; one instance per thread (it owns Pinocchio data)."""

    def __init__(self, config: IKConfig = IKConfig()) -> None:
        import pinocchio as pin

        self.pin = pin
        self.config = config
        self.kin = g1_kinematics()
        self.model = self.kin.model
        self.data = self.model.createData()
        self._frame_ids: dict[str, int] = {}
        self._layouts: dict[tuple, _Layout] = {}
        lim = joint_limits()
        self._lower = lim.lower + config.limit_margin
        self._upper = lim.upper - config.limit_margin
        # rad/s each joint may move (SDK order): the motors' limits, scaled, capped by max_joint_speed
        self.velocity_bound = np.minimum(VELOCITY_LIMIT * config.velocity_limit_scale, config.max_joint_speed)
        self._bounded = bool(np.isfinite(self.velocity_bound).all())
        self._vidx = self.kin.velocity_indices  # Pinocchio v index of each SDK joint
        self._nv = self.model.nv
        # the same indices as slices where they are contiguous (the MJCF's order is the SDK's): cheaper per use
        self._vj = _as_slice(self._vidx)
        self._qj = _as_slice(self.kin._q_index)
        # each velocity column's joint-limit room is these minus the joint's angle (the root's: its per-iteration step limit)
        self._room_lo, self._room_hi = np.empty(self._nv), np.empty(self._nv)
        self._room_lo[:6], self._room_hi[:6] = -config.root_step_limit, config.root_step_limit
        self._room_lo[self._vj], self._room_hi[self._vj] = self._lower, self._upper
        self._links = LinkPoses()
        self._last_diagonal: tuple[float, np.ndarray] | None = None
        # MuJoCo's qpos from Pinocchio's q: root position, quaternion x y z w -> w x y z, the joints in SDK order
        self._q_to_qpos = np.concatenate([[0, 1, 2, 6, 3, 4, 5], self.kin._q_index]).astype(np.int64)

    def _diagonal(self, w_post: float | np.ndarray) -> np.ndarray:
        """(nv, nv) diagonal the least-squares Hessian gets: Levenberg-Marquardt damping, and the posture weight on the
        joints; the last one kept (a streaming retargeter passes the same weight every frame)."""
        cached = self._last_diagonal
        scalar = isinstance(w_post, float)
        if cached is not None and scalar and cached[0] == w_post:
            return cached[1]
        diagonal = np.full(self._nv, self.config.damping)
        diagonal[self._vj] += w_post
        diagonal = np.diag(diagonal)
        self._last_diagonal = (w_post, diagonal) if scalar else None
        return diagonal

    def _q(self, root_pos: np.ndarray, root_quat: np.ndarray, joint_pos: np.ndarray) -> np.ndarray:
        """Pinocchio q of a configuration (`G1Kinematics.to_pinocchio_q`'s layout), its quaternion normalised in plain
        floats: this runs every solve, where numpy's per-call cost on a 4-vector dominates."""
        q = np.empty(self.model.nq)
        q[0:3] = root_pos
        q[3:7] = _unit_xyzw(root_quat)
        q[self._qj] = joint_pos
        return q

    def frame_id(self, name: str) -> int:
        fid = self._frame_ids.get(name)
        if fid is None:
            if not self.model.existFrame(name):
                raise KeyError(f"G1 has no frame {name!r} (links of BODY_NAMES and the MJCF sites are available)")
            fid = self.model.getFrameId(name)
            self._frame_ids[name] = fid
        return fid

    def link_poses(self, state: IKState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World positions (30, 3), orientations (30, 4, w x y z, w >= 0) and rotation matrices (30, 3, 3) of every
        link (`BODY_NAMES` order) at a configuration: one MuJoCo forward kinematics, cheaper than `frame_poses`."""
        return self._links(state.root_pos, state.root_quat, state.joint_pos)

    def frame_poses(self, state: IKState, frames: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """World positions (n, 3) and orientations (n, 4, wxyz, w >= 0) of named frames at a configuration."""
        pin = self.pin
        q = self._q(state.root_pos, state.root_quat, state.joint_pos)
        pin.framesForwardKinematics(self.model, self.data, q)
        oMf = self.data.oMf
        xyzquat = np.array([pin.SE3ToXYZQUAT(oMf[self.frame_id(f)]) for f in frames])  # x y z, qx qy qz qw
        quat = xyzquat[:, [6, 3, 4, 5]]
        quat[quat[:, 0] < 0] *= -1.0
        return xyzquat[:, :3].copy(), quat

    def _prepare(self, tasks: list[FrameTask]) -> "_Rows":
        """The tasks as rows of the least-squares problem. The layout is kept between calls with the same
        frames and kinds of target (a streaming retargeter's every frame); targets and weights are read each call."""
        key, weights, rot_weights, positions, rot_targets = [], [], [], [], []
        for t in tasks:
            p = t.position is not None and t.position_weight > 0
            r = t.orientation is not None and t.orientation_weight > 0
            key.append((t.frame, p, r, t.joints))
            if p:
                weights.append(t.position_weight)
                positions.append(t.position)
            if r:
                rot_weights.append(t.orientation_weight)
                R = t.orientation
                if not (isinstance(R, np.ndarray) and R.dtype == np.float64):
                    R = np.asarray(R, dtype=np.float64)
                if R.shape == (4,):
                    R = rot.quat_to_matrix(R)
                elif R.shape != (3, 3):
                    raise ValueError(f"task {t.frame}: orientation must be a w x y z quaternion or a 3x3 matrix, got shape {R.shape}")
                rot_targets.append(R)
        key = tuple(key)
        layout = self._layouts.get(key)
        if layout is None:
            layout = self._layout(tasks, [k[1] for k in key], [k[2] for k in key])
            if len(self._layouts) >= 16:
                self._layouts.clear()
            self._layouts[key] = layout
        pos_targets = np.array(positions, dtype=np.float64).reshape(-1, 3)
        rot_array = np.array(rot_targets) if rot_targets else np.empty((0, 3, 3))
        sqrt_weight = np.sqrt(np.array(weights + rot_weights, dtype=np.float64))[layout.block_of_row]
        return _Rows(layout, sqrt_weight, pos_targets, rot_array)

    def _layout(self, tasks: list[FrameTask], has_pos: list[bool], has_rot: list[bool]) -> "_Layout":
        cfg = self.config
        fids = [self.frame_id(t.frame) for t in tasks]
        unique = list(dict.fromkeys(fids))
        slot = [unique.index(f) for f in fids]  # each task's frame among the unique ones
        rows, limits, row_task = [], [], []
        for first, wanted, limit in ((0, has_pos, cfg.max_position_error), (3, has_rot, cfg.max_orientation_error)):
            for k, on in enumerate(wanted):
                if on:
                    rows += [6 * slot[k] + first, 6 * slot[k] + first + 1, 6 * slot[k] + first + 2]
                    row_task += [k] * 3
                    limits.append(limit)
        link_rows = world_map = world_mask = None
        mask = None
        pin = self.pin
        if all(t.frame in BODY_INDEX and self.model.frames[f].type == pin.FrameType.BODY for t, f in zip(tasks, fids)):
            body = [BODY_INDEX[t.frame] + 1 for t in tasks]  # + 1: MuJoCo's world body comes first
            link_rows = (np.array([body[k] for k, p in enumerate(has_pos) if p], dtype=np.int64),
                         np.array([body[k] for k, r in enumerate(has_rot) if r], dtype=np.int64))
            support = np.zeros((len(tasks), self._nv))
            for k, f in enumerate(fids):
                for j in self.model.supports[self.model.frames[f].parentJoint]:
                    if j > 0:  # the universe joint has no velocity
                        joint = self.model.joints[j]
                        support[k, joint.idx_v: joint.idx_v + joint.nv] = 1.0
            world_map = np.zeros((len(rows), 6))
            world_map[np.arange(len(rows)), np.array(rows) % 6] = 1.0  # (linear rows 0-2, angular rows 3-5 of data.J)
        mask = None
        if any(t.joints is not None for t in tasks):
            task_mask = np.ones((len(tasks), self._nv))
            for k, t in enumerate(tasks):
                if t.joints is not None:
                    task_mask[k] = 0.0
                    task_mask[k, self._vidx[list(t.joints)]] = 1.0
            mask = task_mask[np.array(row_task, dtype=np.int64)]
        if link_rows is not None:
            world_mask = support[np.array(row_task, dtype=np.int64)] * (1.0 if mask is None else mask)
        return _Layout(
            frame_ids=unique,
            rows=np.array(rows, dtype=np.int64),
            block_of_row=np.repeat(np.arange(len(limits)), 3),
            limit=np.array(limits, dtype=np.float64),
            limit_squared=np.square(np.array(limits, dtype=np.float64)),
            pos_frames=np.array([slot[k] for k, p in enumerate(has_pos) if p], dtype=np.int64),
            rot_frames=np.array([slot[k] for k, r in enumerate(has_rot) if r], dtype=np.int64),
            link_rows=link_rows,
            column_mask=mask,
            world_map=world_map,
            world_mask=world_mask,
        )

    def solve(
        self,
        tasks: list[FrameTask],
        init: IKState,
        *,
        dt: float | None = None,
        iterations: int = 2,
        posture: np.ndarray | None = None,
        fix_root: bool = False,
        posture_weight: float | np.ndarray | None = None,
        guess: IKState | None = None,
        root_step: tuple[np.ndarray, float] | None = None,
    ) -> IKState:
        """Move `init` towards the tasks. `dt` (s) enables the joint velocity limits for that time step.

        `posture_weight` (scalar or per joint) overrides the config's pull towards `posture` for this call.
        `guess` (e.g. the previous motion extrapolated) is where the iterations start instead of `init`; the
        velocity limits still count from `init` (the guess is first brought within them and the joint limits).
        `root_step` (centre (3,) m world, radius m) bounds the root's translation from `init` to the centre plus or
        minus the radius on each axis of the root's frame.
        """
        pin = self.pin
        model, data = self.model, self.data
        cfg = self.config
        posture = DEFAULT_JOINT_POS if posture is None else np.asarray(posture, dtype=np.float64)
        w_post = cfg.posture_weight if posture_weight is None else posture_weight
        nv, vj = self._nv, self._vj
        # (numpy's per-call cost dominates these 35-vectors: few calls, np.minimum/np.maximum rather than np.clip)
        budget_hi = np.full(nv, np.inf)
        bounded = dt is not None and self._bounded
        if bounded:
            budget_hi[vj] = self.velocity_bound * dt
        budget_lo = -budget_hi
        R_init = None
        if root_step is not None:
            # the free flyer's velocity is in the root's frame: the world step, turned into it
            R_init = _matrix(init.root_quat)
            centre = R_init.T @ np.asarray(root_step[0], dtype=np.float64)
            budget_lo[:3] = centre - root_step[1]
            budget_hi[:3] = centre + root_step[1]
        start = init if guess is None else guess
        joints = np.array(start.joint_pos, dtype=np.float64)
        root_pos = np.asarray(start.root_pos, dtype=np.float64)
        spent = np.zeros(nv)
        if guess is not None:
            base = np.asarray(init.joint_pos, dtype=np.float64)
            step = joints - base
            if bounded:
                step = np.minimum(np.maximum(step, budget_lo[vj]), budget_hi[vj])
            inside = (base >= self._lower) & (base <= self._upper)  # a joint outside its limits is left where it is
            joints = np.where(inside, np.minimum(np.maximum(base + step, self._lower), self._upper), base)
            spent[vj] = joints - base
            if R_init is not None:
                local = np.minimum(np.maximum(R_init.T @ (root_pos - init.root_pos), np.minimum(budget_lo[:3], 0.0)),
                                   np.maximum(budget_hi[:3], 0.0))
                root_pos = init.root_pos + R_init @ local
                spent[:3] = local
        q = self._q(root_pos, start.root_quat, joints)
        rows = self._prepare(tasks)
        layout = rows.layout
        # each row's weight, zero in the columns its task may not move: one product per iteration
        if layout.link_rows is not None:
            row_scale = layout.world_mask * rows.sqrt_weight[:, None]
            world_map = layout.world_map.copy()
            n_pos_rows = 3 * len(layout.pos_frames)
        else:
            row_scale = rows.sqrt_weight[:, None] if layout.column_mask is None else layout.column_mask * rows.sqrt_weight[:, None]
        sqrt_w = rows.sqrt_weight
        diagonal = self._diagonal(w_post)
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        get_jacobian, log3, oMf = pin.getFrameJacobian, pin.log3, data.oMf
        frame_ids, jac_rows, pos_frames, rot_frames = layout.frame_ids, layout.rows, layout.pos_frames, layout.rot_frames
        room_lo, room_hi = self._room_lo, self._room_hi
        joints_v = np.zeros(nv)
        links, q_to_qpos, link_rows = self._links, self._q_to_qpos, layout.link_rows
        for _ in range(max(1, iterations)):
            pin.computeJointJacobians(model, data, q)
            if link_rows is not None:
                links.forward(q[q_to_qpos])
                positions, rotations = links.positions[link_rows[0]], links.matrices[link_rows[1]].reshape(-1, 3, 3)
                # each position row: minus its frame position's cross-product matrix on the angular rows
                world_map[:n_pos_rows, 3:] = (positions @ _MINUS_CROSS).reshape(n_pos_rows, 3)
                Aw = (world_map @ data.J) * row_scale
            else:
                Aw = np.concatenate([get_jacobian(model, data, fid, lwa) for fid in frame_ids])[jac_rows] * row_scale
                pin.updateFramePlacements(model, data)
                placement = np.array([oMf[fid].homogeneous for fid in frame_ids])  # (frames, 4, 4)
                positions, rotations = placement[pos_frames, :3, 3], placement[rot_frames, :3, :3]
            blocks = np.empty((len(layout.limit), 3))  # error blocks, positions then orientations (the rows' order)
            blocks[: len(pos_frames)] = rows.pos_targets - positions
            if len(rot_frames):
                relative = rows.rot_targets @ rotations.transpose(0, 2, 1)
                blocks[len(pos_frames):] = [log3(R) for R in relative]
            # errors beyond their limit are shortened, so Gauss-Newton steps stay in the linear range
            squares = (blocks * blocks).sum(axis=1)
            if (squares > layout.limit_squared).any():
                blocks = blocks * np.minimum(1.0, layout.limit / np.maximum(np.sqrt(squares), 1e-300))[:, None]
            bw = blocks.ravel() * sqrt_w
            H = Aw.T @ Aw
            H += diagonal
            g = -(Aw.T @ bw)
            # posture regularisation on the joints
            g[vj] -= w_post * (posture - joints)
            joints_v[vj] = joints
            lo = np.maximum(budget_lo - spent, room_lo - joints_v)
            hi = np.minimum(budget_hi - spent, room_hi - joints_v)
            if fix_root:
                lo[:6] = 0.0
                hi[:6] = 0.0
            # joints already outside their limits (a bad warm start) may move back but not further out
            np.minimum(lo, 0.0, out=lo)
            np.maximum(hi, 0.0, out=hi)
            dq = solve_box_qp(H, g, lo, hi)
            q = pin.integrate(model, q, dq)
            spent += dq
            joints = q[self._qj]
        x, y, z, w = q[3:7].tolist()
        return IKState(q[0:3].copy(), _unit_wxyz(w, x, y, z), np.array(joints, dtype=np.float64))


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """`index` as the equivalent slice when it is a contiguous ascending range, else itself."""
    index = np.asarray(index)
    if len(index) and np.array_equal(index, np.arange(index[0], index[0] + len(index))):
        return slice(int(index[0]), int(index[0]) + len(index))
    return index


def _unit_wxyz(w: float, x: float, y: float, z: float) -> np.ndarray:
    """The w x y z quaternion normalised (`rotations.quat_normalize`: a zero quaternion stays zero), in plain floats."""
    n = math.sqrt(w * w + x * x + y * y + z * z)
    n = n if n > 0.0 else 1.0
    return np.array([w / n, x / n, y / n, z / n])


def _unit_xyzw(quat_wxyz) -> list[float]:
    """A w x y z quaternion normalised and reordered x y z w (Pinocchio's order), in plain floats."""
    w, x, y, z = quat_wxyz.tolist() if isinstance(quat_wxyz, np.ndarray) else quat_wxyz
    n = math.sqrt(w * w + x * x + y * y + z * z)
    n = n if n > 0.0 else 1.0
    return [x / n, y / n, z / n, w / n]


def _matrix(q: np.ndarray) -> np.ndarray:
    """The rotation matrix of one w x y z quaternion (plain floats: cheaper than the batched `rotations` form)."""
    w, x, y, z = q.tolist() if isinstance(q, np.ndarray) else (float(v) for v in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


_LLT_SUCCESS = _eigenpy.ComputationInfo.Success
# p (3,) @ this (3, 9), reshaped (3, 3): minus the cross-product matrix of p (-[p]x, so that -[p]x w = w x p)
_MINUS_CROSS = -np.array([[0, 0, 0, 0, 0, -1, 0, 1, 0], [0, 0, 1, 0, 0, 0, -1, 0, 0], [0, -1, 0, 1, 0, 0, 0, 0, 0]], dtype=np.float64)


def _solve_spd(H: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with H x = b, H symmetric positive definite: Eigen's Cholesky through eigenpy (Pinocchio's bindings are
    built on it), about half numpy's per-call cost at these sizes; numpy's LU where the factorisation fails."""
    llt = _eigenpy.LLT(H)
    if llt.info() == _LLT_SUCCESS:
        return llt.solve(b).reshape(b.shape)  # (eigenpy hands a 1-vector back as 1 x 1)
    return np.linalg.solve(H, b)


def solve_box_qp(H: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray, max_iter: int = 60) -> np.ndarray:
    """argmin 1/2 x'Hx + g'x subject to lo <= x <= hi, H symmetric positive definite (active-set method).

    Variables at a bound stay there while their multiplier has the right sign; each pass solves the
    free subsystem, steps as far as the bounds allow and adds the blocking variable, or releases the
    bound variable whose multiplier is wrong. Exact in finitely many passes for these small problems.
    """
    n = len(g)
    # most problems have no active bound: the unconstrained minimiser, when feasible, is the answer
    x_free = _solve_spd(H, -g)
    if (x_free >= lo).all() and (x_free <= hi).all():  # ndarray methods: np.all's dispatch costs more than the test here
        return x_free
    x = np.minimum(np.maximum(np.zeros(n), lo), hi)
    at_lo = x <= lo
    at_hi = x >= hi
    movable = ~(lo >= hi)  # equality-constrained variables never move
    for _ in range(max_iter):
        bound = at_lo | at_hi
        if not bound.any():
            x_target = x_free  # no variable held: the unconstrained minimiser, solved above
            free = ~bound
        else:
            free = ~bound
            x_target = x.copy()
            if free.any():
                rows = H[free]
                x_target[free] = _solve_spd(rows[:, free], -(g[free] + rows @ np.where(bound, x, 0.0)))
        step = x_target - x
        reach = x + step
        up = down = None
        if (free & ((reach > hi) | (reach < lo))).any():  # some free variable would leave the box
            up = free & (reach > hi) & (step > 1e-15)
            down = free & (reach < lo) & (step < -1e-15)
        if up is not None and (up.any() or down.any()):
            # the largest alpha in [0, 1] keeping free variables within bounds: the first bound the step meets
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                ratio = np.where(up, (hi - x) / step, np.where(down, (lo - x) / step, np.inf))
            blocking = int(np.argmin(ratio))
            alpha = float(ratio[blocking])
            if alpha < 1.0:
                x = x + alpha * step
                if step[blocking] > 0:
                    x[blocking] = hi[blocking]
                    at_hi[blocking] = True
                else:
                    x[blocking] = lo[blocking]
                    at_lo[blocking] = True
                continue
        x = reach
        grad = H @ x + g
        # multipliers: at a lower bound the gradient must be >= 0, at an upper bound <= 0
        wrong = ((at_lo & (grad < -1e-12)) | (at_hi & (grad > 1e-12))) & movable
        if not wrong.any():
            return x
        candidates = np.flatnonzero(wrong)
        worst = candidates[np.argmax(np.abs(grad[candidates]))]
        at_lo[worst] = at_hi[worst] = False
    return x
