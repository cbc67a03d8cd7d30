"""Differential inverse kinematics of the G1 on Pinocchio, with joint position and velocity limits.

Each iteration solves a small box-constrained least-squares problem for the configuration
displacement dq (free-flyer root 6 + 29 joints):

    minimise  sum_i w_i |J_i dq - e_i|^2 + w_post |dq_j - (q_post - q)_j|^2 + lambda |dq|^2
    subject to  joint limits  lo - q <= dq_j <= hi - q,  and  |dq_j| <= v_max dt

where e_i is a frame task's position error (world) or orientation error (log map, world). Warm
started from the previous solution, one or two iterations per streamed frame are enough.
It serves retargeting (human -> G1), procedural motion generation and the VLA FK bridge.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT, VELOCITY_LIMIT, joint_limits
from omniclone.embodiment.kinematics import g1_kinematics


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
    """Tasks laid out as least-squares rows: which rows of the stacked 6-row frame Jacobians, in which order."""

    frame_ids: list[int]  # each frame once, however many tasks drive it
    rows: np.ndarray  # into the (6 * frames) stacked Jacobian rows, task by task
    block_of_row: np.ndarray  # the 3-row error block (one per position or orientation target) of each row
    limit: np.ndarray  # per error block, m or rad
    pos_frames: np.ndarray  # index into frame_ids of each position target
    rot_frames: np.ndarray  # likewise for each orientation target
    block_order: np.ndarray  # error blocks [positions..., orientations...] -> row order
    column_mask: np.ndarray | None  # (rows, nv) 0 where a task may not move a velocity column; None: no task restricted


@dataclass
class _Rows:
    """One solve's tasks: their layout, and this call's row weights and targets."""

    layout: _Layout
    sqrt_weight: np.ndarray  # per row
    pos_targets: np.ndarray  # (n_pos, 3)
    rot_targets: list[np.ndarray]  # (3, 3) each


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

    def frame_id(self, name: str) -> int:
        fid = self._frame_ids.get(name)
        if fid is None:
            if not self.model.existFrame(name):
                raise KeyError(f"G1 has no frame {name!r} (links of BODY_NAMES and the MJCF sites are available)")
            fid = self.model.getFrameId(name)
            self._frame_ids[name] = fid
        return fid

    def frame_poses(self, state: IKState, frames: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """World positions (n, 3) and orientations (n, 4, wxyz, w >= 0) of named frames at a configuration."""
        pin = self.pin
        q = self.kin.to_pinocchio_q(state.root_pos, state.root_quat, state.joint_pos)
        pin.framesForwardKinematics(self.model, self.data, q)
        oMf = self.data.oMf
        xyzquat = np.array([pin.SE3ToXYZQUAT(oMf[self.frame_id(f)]) for f in frames])  # x y z, qx qy qz qw
        quat = xyzquat[:, [6, 3, 4, 5]]
        quat[quat[:, 0] < 0] *= -1.0
        return xyzquat[:, :3].copy(), quat

    def _prepare(self, tasks: list[FrameTask]) -> "_Rows":
        """The tasks as rows of the least-squares problem. The layout is kept between calls with the same
        frames and kinds of target (a streaming retargeter's every frame); targets and weights are read each call."""
        has_pos = [t.position is not None and t.position_weight > 0 for t in tasks]
        has_rot = [t.orientation is not None and t.orientation_weight > 0 for t in tasks]
        key = tuple(zip([t.frame for t in tasks], has_pos, has_rot, [t.joints for t in tasks]))
        layout = self._layouts.get(key)
        if layout is None:
            layout = self._layout(tasks, has_pos, has_rot)
            if len(self._layouts) >= 16:
                self._layouts.clear()
            self._layouts[key] = layout
        weights, rot_targets = [], []
        for t, p, r in zip(tasks, has_pos, has_rot):
            if p:
                weights.append(t.position_weight)
            if r:
                weights.append(t.orientation_weight)
                R = np.asarray(t.orientation, dtype=np.float64)
                if R.shape == (4,):
                    R = rot.quat_to_matrix(R)
                elif R.shape != (3, 3):
                    raise ValueError(f"task {t.frame}: orientation must be a w x y z quaternion or a 3x3 matrix, got shape {R.shape}")
                rot_targets.append(R)
        pos_targets = np.array([t.position for t, p in zip(tasks, has_pos) if p], dtype=np.float64).reshape(-1, 3)
        sqrt_weight = np.sqrt(np.array(weights, dtype=np.float64))[layout.block_of_row]
        return _Rows(layout, sqrt_weight, pos_targets, rot_targets)

    def _layout(self, tasks: list[FrameTask], has_pos: list[bool], has_rot: list[bool]) -> "_Layout":
        cfg = self.config
        fids = [self.frame_id(t.frame) for t in tasks]
        unique = list(dict.fromkeys(fids))
        slot = [unique.index(f) for f in fids]  # each task's frame among the unique ones
        rows, limits, row_task = [], [], []
        for k, (p, r) in enumerate(zip(has_pos, has_rot)):
            if p:
                rows += [6 * slot[k], 6 * slot[k] + 1, 6 * slot[k] + 2]
                row_task += [k] * 3
                limits.append(cfg.max_position_error)
            if r:
                rows += [6 * slot[k] + 3, 6 * slot[k] + 4, 6 * slot[k] + 5]
                row_task += [k] * 3
                limits.append(cfg.max_orientation_error)
        # error blocks are computed as [positions..., orientations...]; rows go task by task
        keys = [2 * k for k in range(len(tasks)) if has_pos[k]] + [2 * k + 1 for k in range(len(tasks)) if has_rot[k]]
        mask = None
        if any(t.joints is not None for t in tasks):
            task_mask = np.ones((len(tasks), self._nv))
            for k, t in enumerate(tasks):
                if t.joints is not None:
                    task_mask[k] = 0.0
                    task_mask[k, self._vidx[list(t.joints)]] = 1.0
            mask = task_mask[np.array(row_task, dtype=np.int64)]
        return _Layout(
            frame_ids=unique,
            rows=np.array(rows, dtype=np.int64),
            block_of_row=np.repeat(np.arange(len(limits)), 3),
            limit=np.array(limits, dtype=np.float64),
            pos_frames=np.array([slot[k] for k, p in enumerate(has_pos) if p], dtype=np.int64),
            rot_frames=np.array([slot[k] for k, r in enumerate(has_rot) if r], dtype=np.int64),
            block_order=np.argsort(np.array(keys, dtype=np.int64), kind="stable"),
            column_mask=mask,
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
        nv, vidx = self._nv, self._vidx
        budget_lo = np.full(nv, -np.inf)
        budget_hi = np.full(nv, np.inf)
        bounded = dt is not None and self._bounded
        if bounded:
            budget_lo[vidx] = -self.velocity_bound * dt
            budget_hi[vidx] = self.velocity_bound * dt
        R_init = None
        if root_step is not None:
            # the free flyer's velocity is in the root's frame: the world step, turned into it
            R_init = _matrix(init.root_quat)
            centre = R_init.T @ np.asarray(root_step[0], dtype=np.float64)
            budget_lo[:3] = centre - root_step[1]
            budget_hi[:3] = centre + root_step[1]
        start = init if guess is None else guess
        joints = np.asarray(start.joint_pos, dtype=np.float64).copy()
        root_pos = np.asarray(start.root_pos, dtype=np.float64)
        spent = np.zeros(nv)
        if guess is not None:
            base = np.asarray(init.joint_pos, dtype=np.float64)
            step = joints - base
            if bounded:
                step = np.clip(step, budget_lo[vidx], budget_hi[vidx])
            inside = (base >= self._lower) & (base <= self._upper)  # a joint outside its limits is left where it is
            joints = np.where(inside, np.clip(base + step, self._lower, self._upper), base)
            spent[vidx] = joints - base
            if R_init is not None:
                local = np.clip(R_init.T @ (root_pos - init.root_pos), np.minimum(budget_lo[:3], 0.0), np.maximum(budget_hi[:3], 0.0))
                root_pos = init.root_pos + R_init @ local
                spent[:3] = local
        q = self.kin.to_pinocchio_q(root_pos, start.root_quat, joints)
        rows = self._prepare(tasks)
        layout, sqrt_w = rows.layout, rows.sqrt_weight
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        get_jacobian, log3, oMf = pin.getFrameJacobian, pin.log3, data.oMf
        # each velocity column's joint-limit room is these minus the joint's angle (the root's: its per-iteration step limit)
        room_lo, room_hi = np.empty(nv), np.empty(nv)
        room_lo[:6], room_hi[:6] = -cfg.root_step_limit, cfg.root_step_limit
        room_lo[vidx], room_hi[vidx] = self._lower, self._upper
        joints_v = np.zeros(nv)
        for _ in range(max(1, iterations)):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            A = np.array([get_jacobian(model, data, fid, lwa) for fid in layout.frame_ids]).reshape(-1, nv)[layout.rows]
            if layout.column_mask is not None:
                A *= layout.column_mask
            placement = np.array([oMf[fid].homogeneous for fid in layout.frame_ids])  # (frames, 4, 4)
            errors = [rows.pos_targets - placement[layout.pos_frames, :3, 3]]
            errors += [log3(R @ placement[f, :3, :3].T)[None] for f, R in zip(layout.rot_frames, rows.rot_targets)]
            blocks = np.concatenate(errors)[layout.block_order]
            # errors beyond their limit are shortened, so Gauss-Newton steps stay in the linear range
            norms = np.sqrt(np.einsum("ij,ij->i", blocks, blocks))
            scale = np.minimum(1.0, layout.limit / np.maximum(norms, 1e-300))
            Aw = A * sqrt_w[:, None]
            bw = (blocks * scale[:, None]).ravel() * sqrt_w
            H = Aw.T @ Aw
            H.flat[:: nv + 1] += cfg.damping
            g = -(Aw.T @ bw)
            # posture regularisation on the joints
            H[vidx, vidx] += w_post
            g[vidx] -= w_post * (posture - joints)
            joints_v[vidx] = joints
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
            joints = q[self.kin._q_index]
        root_pos, root_quat, joint_pos = self.kin.from_pinocchio_q(q)
        return IKState(root_pos, rot.quat_normalize(root_quat), joint_pos)


def _matrix(q: np.ndarray) -> np.ndarray:
    """The rotation matrix of one w x y z quaternion (plain floats: cheaper than the batched `rotations` form)."""
    w, x, y, z = (float(v) for v in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def solve_box_qp(H: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray, max_iter: int = 60) -> np.ndarray:
    """argmin 1/2 x'Hx + g'x subject to lo <= x <= hi, H symmetric positive definite (active-set method).

    Variables at a bound stay there while their multiplier has the right sign; each pass solves the
    free subsystem, steps as far as the bounds allow and adds the blocking variable, or releases the
    bound variable whose multiplier is wrong. Exact in finitely many passes for these small problems.
    """
    n = len(g)
    # most problems have no active bound: the unconstrained minimiser, when feasible, is the answer
    x = np.linalg.solve(H, -g)
    if (x >= lo).all() and (x <= hi).all():  # ndarray methods: np.all's dispatch costs more than the test here
        return x
    x = np.clip(np.zeros(n), lo, hi)
    at_lo = x <= lo
    at_hi = x >= hi
    fixed_eq = lo >= hi  # equality-constrained variables never move
    for _ in range(max_iter):
        free = ~(at_lo | at_hi)
        x_target = x.copy()
        if free.any():
            rhs = -(g[free] + H[np.ix_(free, ~free)] @ x[~free])
            x_target[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
        step = x_target - x
        # largest alpha in [0, 1] keeping free variables within bounds
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            ratio = np.where(
                free & (x + step > hi) & (step > 1e-15),
                (hi - x) / step,
                np.where(free & (x + step < lo) & (step < -1e-15), (lo - x) / step, np.inf),
            )
        blocking = int(np.argmin(ratio))
        alpha = float(ratio[blocking])
        if alpha >= 1.0:
            alpha, blocking = 1.0, -1
        x = x + alpha * step
        if blocking >= 0:
            if step[blocking] > 0:
                x[blocking] = hi[blocking]
                at_hi[blocking] = True
            else:
                x[blocking] = lo[blocking]
                at_lo[blocking] = True
            continue
        grad = H @ x + g
        # multipliers: at a lower bound the gradient must be >= 0, at an upper bound <= 0
        wrong_lo = at_lo & (grad < -1e-12) & ~fixed_eq
        wrong_hi = at_hi & (grad > 1e-12) & ~fixed_eq
        candidates = np.flatnonzero(wrong_lo | wrong_hi)
        if candidates.size == 0:
            return x
        worst = candidates[np.argmax(np.abs(grad[candidates]))]
        at_lo[worst] = at_hi[worst] = False
    return x

