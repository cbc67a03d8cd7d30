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
    """Drive a link or site frame to a world position and/or orientation (w x y z)."""

    frame: str
    position: np.ndarray | None = None
    orientation: np.ndarray | None = None
    position_weight: float = 1.0
    orientation_weight: float = 0.1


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
        lim = joint_limits()
        self._lower = lim.lower + config.limit_margin
        self._upper = lim.upper - config.limit_margin
        self._vel = np.minimum(VELOCITY_LIMIT * config.velocity_limit_scale, config.max_joint_speed)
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
        """World positions (n, 3) and orientations (n, 4, wxyz) of named frames at a configuration."""
        pin = self.pin
        q = self.kin.to_pinocchio_q(state.root_pos, state.root_quat, state.joint_pos)
        pin.framesForwardKinematics(self.model, self.data, q)
        pos = np.array([self.data.oMf[self.frame_id(f)].translation for f in frames])
        quat = rot.matrix_to_quat(np.array([self.data.oMf[self.frame_id(f)].rotation for f in frames]))
        return pos, quat

    def _prepare(self, tasks: list[FrameTask]):
        """Per task: frame id, target position, target rotation matrix, per-row weights (converted once)."""
        with_rot = [t for t in tasks if t.orientation is not None and t.orientation_weight > 0]
        mats = rot.quat_to_matrix(np.array([t.orientation for t in with_rot], dtype=np.float64)) if with_rot else []
        mat_of = {id(t): m for t, m in zip(with_rot, mats)}
        prepared = []
        for t in tasks:
            has_pos = t.position is not None and t.position_weight > 0
            prepared.append(
                (
                    self.frame_id(t.frame),
                    np.asarray(t.position, dtype=np.float64) if has_pos else None,
                    mat_of.get(id(t)),
                    np.full(3, t.position_weight),
                    np.full(3, t.orientation_weight),
                )
            )
        return prepared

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
    ) -> IKState:
        """Move `init` towards the tasks. `dt` (s) enables the joint velocity limits for that time step.

        `posture_weight` (scalar or per joint) overrides the config's pull towards `posture` for this call.
        """
        pin = self.pin
        cfg = self.config
        q = self.kin.to_pinocchio_q(init.root_pos, init.root_quat, init.joint_pos)
        joints = np.asarray(init.joint_pos, dtype=np.float64).copy()
        posture = DEFAULT_JOINT_POS if posture is None else np.asarray(posture, dtype=np.float64)
        w_post = cfg.posture_weight if posture_weight is None else posture_weight
        nv = self._nv
        budget_lo = np.full(nv, -np.inf)
        budget_hi = np.full(nv, np.inf)
        if dt is not None and np.all(np.isfinite(self._vel)):
            budget_lo[self._vidx] = -self._vel * dt
            budget_hi[self._vidx] = self._vel * dt
        spent = np.zeros(nv)
        prepared = self._prepare(tasks)
        for _ in range(max(1, iterations)):
            pin.computeJointJacobians(self.model, self.data, q)
            pin.updateFramePlacements(self.model, self.data)
            rows, errs, weights = [], [], []
            for fid, position, R_target, wp, wo in prepared:
                oMf = self.data.oMf[fid]
                J = pin.getFrameJacobian(self.model, self.data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
                if position is not None:
                    rows.append(J[:3])
                    errs.append(_shorten(position - oMf.translation, cfg.max_position_error))
                    weights.append(wp)
                if R_target is not None:
                    rows.append(J[3:])
                    errs.append(_shorten(pin.log3(R_target @ oMf.rotation.T), cfg.max_orientation_error))
                    weights.append(wo)
            A = np.concatenate(rows) if rows else np.zeros((0, nv))
            b = np.concatenate(errs) if errs else np.zeros(0)
            w = np.concatenate(weights) if weights else np.zeros(0)
            Aw = A * w[:, None]
            H = A.T @ Aw + cfg.damping * np.eye(nv)
            g = -(Aw.T @ b)
            # posture regularisation on the joints
            H[self._vidx, self._vidx] += w_post
            g[self._vidx] -= w_post * (posture - joints)
            lo = budget_lo - spent
            hi = budget_hi - spent
            lo[self._vidx] = np.maximum(lo[self._vidx], self._lower - joints)
            hi[self._vidx] = np.minimum(hi[self._vidx], self._upper - joints)
            if fix_root:
                lo[:6] = 0.0
                hi[:6] = 0.0
            else:
                lo[:6] = np.maximum(lo[:6], -cfg.root_step_limit)
                hi[:6] = np.minimum(hi[:6], cfg.root_step_limit)
            # joints already outside their limits (a bad warm start) may move back but not further out
            lo = np.minimum(lo, 0.0)
            hi = np.maximum(hi, 0.0)
            dq = solve_box_qp(H, g, lo, hi)
            q = pin.integrate(self.model, q, dq)
            spent += dq
            joints = q[self.kin._q_index]
        root_pos, root_quat, joint_pos = self.kin.from_pinocchio_q(q)
        return IKState(root_pos, rot.quat_normalize(root_quat), joint_pos)


def _shorten(e: np.ndarray, limit: float) -> np.ndarray:
    norm = float(np.sqrt(e @ e))
    return e * (limit / norm) if norm > limit else e


def solve_box_qp(H: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray, max_iter: int = 60) -> np.ndarray:
    """argmin 1/2 x'Hx + g'x subject to lo <= x <= hi, H symmetric positive definite (active-set method).

    Variables at a bound stay there while their multiplier has the right sign; each pass solves the
    free subsystem, steps as far as the bounds allow and adds the blocking variable, or releases the
    bound variable whose multiplier is wrong. Exact in finitely many passes for these small problems.
    """
    n = len(g)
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
        with np.errstate(divide="ignore", invalid="ignore"):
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

