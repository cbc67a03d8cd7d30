"""Realise `MotionTargets` on the G1 with differential IK: root prescribed, joints solved frame by frame.

Each frame warm-starts from the last with joint velocity limits for one frame period, so the joint
trajectory is as smooth as the targets allow. For quasi-static frames a first pass finds the
horizontal root shift that puts the centre of mass over the middle of the feet; the shifts are
smoothed and interpolated across the other frames, then the final pass solves with them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omniclone import rotations as rot
from omniclone.bench.motiongen.footgeom import foot_geometry
from omniclone.bench.motiongen.targets import MotionTargets
from omniclone.embodiment.bodies import FOOT_INDICES, FOOT_SITES, HAND_INDICES, HANDS
from omniclone.motion.clip import MotionClip
from omniclone.retarget.ik import FrameTask, G1IK, IKConfig, IKState

FIRST_FRAME_ITERATIONS = 40
FRAME_ITERATIONS = 3
BALANCE_PASSES = 2
BALANCE_GAIN = 1.15  # the soles stay put, so shifting the root moves the CoM a little less: over-shift
BALANCE_SMOOTHING_S = 0.2  # moving-average window of the root shifts
BALANCE_STRIDE = 4  # the CoM shift is measured every few frames and interpolated between them
FOOT_WEIGHTS = (10.0, 3.0)  # position, orientation: the soles are hard constraints in practice
TORSO_WEIGHT = 0.3
HAND_WEIGHT = 1.0
HAND_ORIENTATION_WEIGHT = 0.3  # where targets give the wrists an orientation (a grasp)
POSTURE_WEIGHT = 2e-3  # keeps redundant joints (wrists, waist) near the posture instead of drifting


@dataclass
class Realised:
    clip: MotionClip
    foot_error: float  # worst sole-site position error over the clip (m)
    hand_error: float  # worst hand position error where a hand task was active (m)


class Realiser:
    """One IK solver reused across clips (one per process)."""

    def __init__(self) -> None:
        self.ik = G1IK(IKConfig(limit_margin=0.01, posture_weight=POSTURE_WEIGHT))
        self._pin = self.ik.pin

    def _tasks(self, tg: MotionTargets, i: int) -> list[FrameTask]:
        return frame_tasks(tg, i)

    def centre_of_mass(self, state: IKState) -> np.ndarray:
        q = self.ik.kin.to_pinocchio_q(state.root_pos, state.root_quat, state.joint_pos)
        return np.asarray(self._pin.centerOfMass(self.ik.model, self.ik.data, q)).copy()

    def _solve_all(self, tg: MotionTargets, root_pos: np.ndarray, balance: np.ndarray | None = None, frames=None) -> tuple[np.ndarray, np.ndarray]:
        """Joints (T, 29) for the root trajectory; with `balance`, also the CoM-centring shifts (T, 2)."""
        T = tg.num_frames
        joints = np.empty((T, 29))
        shifts = np.zeros((T, 2))
        state = IKState(root_pos[0].copy(), tg.root_quat[0].copy(), tg.posture[0].copy())
        frames = range(T) if frames is None else frames
        dt = (frames[1] - frames[0]) / tg.fps if len(frames) > 1 else 1.0 / tg.fps
        carried = np.zeros(2)
        for i in frames:
            tasks = self._tasks(tg, i)
            first = i == 0
            iters = FIRST_FRAME_ITERATIONS if first else FRAME_ITERATIONS
            balancing = balance is not None and balance[i]
            shift = carried.copy() if balancing else np.zeros(2)
            for p in range(BALANCE_PASSES if balancing else 1):
                state.root_pos = root_pos[i] + np.array([*shift, 0.0])
                state.root_quat = tg.root_quat[i]
                state = self.ik.solve(tasks, state, dt=None if first else dt, iterations=iters, posture=tg.posture[i], fix_root=True)
                if balancing:
                    com = self.centre_of_mass(state)
                    shift += BALANCE_GAIN * (tg.foot_pos[i, :, :2].mean(axis=0) - com[:2])
            if balancing:
                carried = shift
                shifts[i] = shift
            joints[i] = state.joint_pos
        return joints, shifts

    def realise(self, tg: MotionTargets) -> Realised:
        root_pos = tg.root_pos.copy()
        if tg.balance.any():
            frames = list(range(0, tg.num_frames, BALANCE_STRIDE))
            if frames[-1] != tg.num_frames - 1:
                frames.append(tg.num_frames - 1)
            _, shifts = self._solve_all(tg, root_pos, tg.balance, frames)
            measured = np.zeros(tg.num_frames, dtype=bool)
            measured[frames] = True
            root_pos[:, :2] += _smooth_shifts(shifts, tg.balance & measured, tg.fps)
        joints, _ = self._solve_all(tg, root_pos)
        clip = MotionClip(tg.fps, root_pos, tg.root_quat, joints, name=tg.name, source="omnibench-procedural", meta=dict(tg.meta))
        foot_err, hand_err = _residuals(clip, tg)
        return Realised(clip, foot_err, hand_err)


def frame_tasks(tg: MotionTargets, i: int, hand_pos: np.ndarray | None = None, hand_quat: np.ndarray | None = None) -> list[FrameTask]:
    """The IK tasks of frame `i`: soles, torso, and the driven wrists; `hand_pos` (2, 3) and `hand_quat` (2, 4)
    replace the wrists' targets (a closed-loop operator's corrected ones)."""
    wp, wo = FOOT_WEIGHTS
    ow = np.ones(2) if tg.foot_ori_weight is None else tg.foot_ori_weight[i]
    tasks = [FrameTask(FOOT_SITES[s], tg.foot_pos[i, s], tg.foot_quat[i, s], wp, wo * float(ow[s])) for s in (0, 1)]
    if tg.torso_quat is not None:
        tasks.append(FrameTask("torso_link", None, tg.torso_quat[i], 0.0, TORSO_WEIGHT))
    if tg.hand_pos is not None:
        targets = tg.hand_pos[i] if hand_pos is None else hand_pos
        for s in (0, 1):
            w = 1.0 if tg.hand_weight is None else float(tg.hand_weight[i, s])
            if w > 0:
                quats = hand_quat if hand_quat is not None else None if tg.hand_quat is None else tg.hand_quat[i]
                quat = None if quats is None else quats[s]
                tasks.append(FrameTask(HANDS[s], targets[s], quat, HAND_WEIGHT * w, 0.0 if quat is None else HAND_ORIENTATION_WEIGHT * w))
    return tasks


def _smooth_shifts(shifts: np.ndarray, mask: np.ndarray, fps: float) -> np.ndarray:
    """Shifts measured on `mask` frames, linearly interpolated across the others, then a moving average."""
    T = len(shifts)
    idx = np.flatnonzero(mask)
    t = np.arange(T)
    filled = np.column_stack([np.interp(t, idx, shifts[idx, k]) for k in range(2)])
    half = max(1, int(round(0.5 * BALANCE_SMOOTHING_S * fps)))
    padded = np.concatenate([np.repeat(filled[:1], half, 0), filled, np.repeat(filled[-1:], half, 0)])
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    return np.column_stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(2)])


def _residuals(clip: MotionClip, tg: MotionTargets) -> tuple[float, float]:
    geo = foot_geometry()
    q = clip.body_quat[:, FOOT_INDICES]
    sites = clip.body_pos[:, FOOT_INDICES] + rot.quat_apply(q, np.broadcast_to(geo.site_pos, q.shape[:2] + (3,)))
    foot_err = float(np.linalg.norm(sites - tg.foot_pos, axis=-1).max())
    hand_err = 0.0
    if tg.hand_pos is not None:
        err = np.linalg.norm(clip.body_pos[:, HAND_INDICES] - tg.hand_pos, axis=-1)
        active = np.ones_like(err, dtype=bool) if tg.hand_weight is None else tg.hand_weight > 0
        hand_err = float(err[active].max()) if active.any() else 0.0
    return foot_err, hand_err
