"""Human motion onto the G1, frame by frame (`StreamingRetargeter`) or a whole clip (`retarget`).

Per frame: human key points -> calibrated, floor-consistent G1 link targets (`targets.py`) ->
differential IK with joint and velocity limits warm-started from the previous frame (`ik.py`) ->
a vertical correction so a planted foot touches the floor and no sole goes below it -> a
`ReferenceFrame` with velocities and body poses. Offline retargeting runs the same steps (and the same IK
iterations) without the per-frame body poses and velocities, its floor shift batched over the clip, so
streaming and offline give the same motion.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.bodies import BODY_INDEX, BODY_NAMES, FEET, ROOT_BODY
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, JOINT_NAMES
from omniclone.embodiment.kinematics import g1_kinematics
from omniclone.motion.clip import MotionClip
from omniclone.motion.frame import ReferenceFrame
from omniclone.retarget.calibration import Calibration, CalibrationError, calibrate
from omniclone.retarget.feet import ContactThresholds, lowest_sole_points
from omniclone.retarget.human import HumanFrame, HumanMotion
from omniclone.retarget.ik import FrameTask, G1IK, IKConfig, IKState
from omniclone.retarget.skeleton import KP, NUM_KEYPOINTS, REQUIRED_KEYPOINTS, HumanSkeleton, get_skeleton
from omniclone.retarget.targets import FootConfig, Targets, TargetBuilder, sole_on_floor

_FEET_IDX = np.array([BODY_INDEX[f] for f in FEET])
_ROOT = BODY_INDEX[ROOT_BODY]
_REQUIRED = np.array([KP[r] for r in REQUIRED_KEYPOINTS])


def _times_conj_table() -> np.ndarray:
    """(16, 4): a * conj(b) for w x y z quaternions as one product, the outer products a_i b_j (..., 16) times this
    (the product is bilinear: row 4 i + j is e_i * conj(e_j), from `rotations.quat_mul` itself)."""
    e = np.eye(4)
    return rot.quat_mul(e[:, None, :], rot.quat_conj(e)[None, :, :]).reshape(16, 4)


_TIMES_CONJ = _times_conj_table()
# What each limb target may move. The shoulders follow the trunk (the waist); an elbow or a wrist the waist and
# its own arm's joints; a knee only its own leg's. The root answers to the pelvis target and to the feet
# alone, so a hand or a knee the limb cannot reach this frame (a joint at its speed bound, a human reach
# longer than the G1's) is not chased by squatting or shifting the pelvis: the phantom squats of fast arm
# motion came from the hand targets (weights 1.6 a side against the pelvis's 2, each error clamped to 0.15 m)
# outvoting the pelvis height.
_LEG = {side: tuple(i for i, n in enumerate(JOINT_NAMES) if n.startswith(f"{side}_") and any(p in n for p in ("hip", "knee", "ankle")))
        for side in ("left", "right")}
_WAIST = tuple(i for i, n in enumerate(JOINT_NAMES) if n.startswith("waist_"))
_ARM = {side: _WAIST + tuple(i for i, n in enumerate(JOINT_NAMES) if n.startswith(f"{side}_") and any(p in n for p in ("shoulder", "elbow", "wrist")))
        for side in ("left", "right")}


@dataclass(frozen=True)
class TaskWeights:
    """IK weights of each target (position in 1/m, orientation in 1/rad); planted feet weigh more."""

    pelvis_position: float = 2.0
    pelvis_orientation: float = 0.5
    torso_orientation: float = 0.5
    knee: float = 0.3
    ankle: float = 2.0
    ankle_planted: float = 40.0
    foot_orientation: float = 0.2
    foot_orientation_planted: float = 10.0
    shoulder: float = 0.3
    elbow: float = 0.6
    wrist: float = 1.0


# Joint speed bounds are per joint: the G1 motors' own velocity limits (`embodiment.g1.VELOCITY_LIMIT`,
# 20-37 rad/s), so the reference moves as fast as the human wherever the robot can. One global bound
# (8.5 rad/s before) held the joints behind the human for long stretches of fast mocap (active in 32 % of
# the frames of a LAFAN1 dance clip) and, while the arms lagged, let the IK chase the hands with the pelvis.
# A tighter reference for a given tracker: `joint_speed_scale` < 1, or `max_joint_speed` (every joint).


@dataclass(frozen=True)
class RetargetConfig:
    """How each frame is solved: live streaming and offline retargeting (`OFFLINE_CONFIG`) alike."""

    iterations: int = 2  # IK iterations per frame, warm started from the previous frame
    first_frame_iterations: int = 40  # the first frame starts from the default pose
    velocity_limits: bool = True  # per-joint speed bounds (below) limit each frame's joint change
    joint_speed_scale: float = 1.0  # x the motors' velocity limits, per joint
    max_joint_speed: float | None = None  # rad/s every joint is held to as well; None: the scaled motor limits only
    posture_weight: float = 3e-3  # pull of free joints (wrists, arm twist at a straight elbow) to the default pose
    smoothness_weight: float = 1e-2  # pull of every joint towards its previous-frame angle (no sudden branch switches)
    extrapolate: bool = True  # start each frame's IK from the last two solutions carried on at their velocity
    # Levenberg-Marquardt damping of each IK step: a target just beyond a stretched leg or arm (singular there)
    # makes undamped Gauss-Newton steps overshoot, and the joint chatters frame to frame at its speed bound
    damping: float = 1e-2
    # m/s the root may move faster than the scaled human pelvis: where the planted feet held it away from its target
    # (a stance the G1's legs cannot take), it catches up when a foot lifts instead of jumping; None: unbounded
    root_catch_up_speed: float | None = 1.0
    pelvis_tilt_share: float = 0.5  # part of the trunk's tilt the pelvis takes (the waist takes the rest)
    weights: TaskWeights = field(default_factory=TaskWeights)
    contact: ContactThresholds = field(default_factory=ContactThresholds)
    feet: FootConfig = field(default_factory=FootConfig)


# Offline retargeting solves each frame as streaming does. A third IK iteration per frame (warm started and
# extrapolated, two already converge) changed no figure of benchmarks/retarget_quality.py beyond 0.1 mm, 0.4 cm of
# pelvis depth or one root-step outlier, except synthetic spins' wrist error (13.2 mm with two, 11.1 with three),
# for half again the time per frame.
OFFLINE_CONFIG = RetargetConfig(iterations=2)


def floor_shift(sole: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """Vertical shift (m) that puts the lowest planted sole (contact weight > 0.5) on the floor and no sole below it.

    `sole` (..., 2): each foot's lowest sole point above the floor; `contact` (..., 2) the feet's contact weights.
    """
    if np.ndim(sole) == 1 and len(sole) == 2:  # one frame (streaming): plain floats, cheaper than numpy's calls
        (s0, s1), (c0, c1) = np.asarray(sole).tolist(), np.asarray(contact).tolist()
        planted = [s for s, c in ((s0, c0), (s1, c1)) if c > 0.5]
        return np.float64(max(-min(planted) if planted else 0.0, -min(s0, s1)))
    planted = contact > 0.5
    dz = np.where(planted.any(axis=-1), -np.min(np.where(planted, sole, np.inf), axis=-1), 0.0)
    return np.maximum(dz, -np.min(sole, axis=-1))


def _angular_velocity(quat: np.ndarray, before: np.ndarray, dt: float) -> np.ndarray:
    """World angular velocities (n, 3) that turn unit quaternions `before` (n, 4) into `quat` in `dt`: the rotation
    vector of quat * conj(before) over dt (`rotations.quat_to_axis_angle`, in fewer numpy calls for one frame's links)."""
    turn = (quat[:, :, None] * before[:, None, :]).reshape(-1, 16) @ _TIMES_CONJ
    turn = np.where(turn[:, :1] < 0.0, -turn, turn)  # the shorter way round: w >= 0
    w, v = turn[:, 0], turn[:, 1:]
    s = np.sqrt(np.einsum("ij,ij->i", v, v))
    # angle 2 atan2(s, w) about the axis v / s; 2 v where s vanishes
    scale = np.divide(np.arctan2(s, w), s, out=np.ones_like(s), where=s > 1e-8)
    return v * (scale * (2.0 / dt))[:, None]


class RetargetInputError(ValueError):
    """A frame that cannot be retargeted and no earlier frame to hold (before calibration)."""


@dataclass
class RetargetStats:
    frames: int = 0
    dropped: int = 0  # frames refused (non-increasing time, unusable positions after calibration)
    held_keypoints: int = 0  # key points missing in a frame and held from the previous one


class StreamingRetargeter:
    """Retarget a live human body stream to the G1, one frame per `push`.

    `joint_names` name the rows of the positions pushed as arrays (a `HumanFrame` carries its own).
    The first frame calibrates the operator's scale unless `calibration` is given; `calibrate=False`
    uses human metres unscaled (a baseline). `recalibrate()` measures again on the next frame.
    """

    def __init__(
        self,
        joint_names: tuple[str, ...] | list[str] | None = None,
        *,
        skeleton: str | HumanSkeleton = "auto",
        calibration: Calibration | None = None,
        calibrate: bool = True,
        config: RetargetConfig = RetargetConfig(),
    ) -> None:
        self.config = config
        self._skeleton_arg = skeleton
        self._names: tuple[str, ...] | None = None
        self._kp_index: np.ndarray | None = None
        if joint_names is not None:
            self._bind(tuple(joint_names))
        self.calibration = calibration if calibrate else Calibration.identity()
        self._given_calibration = self.calibration
        speed = float("inf") if config.max_joint_speed is None else float(config.max_joint_speed)
        if not speed > 0:
            raise ValueError(f"max_joint_speed must be positive (rad/s) or None, got {config.max_joint_speed}")
        if not config.joint_speed_scale > 0:
            raise ValueError(f"joint_speed_scale must be positive, got {config.joint_speed_scale}")
        self._ik = G1IK(IKConfig(damping=config.damping, posture_weight=config.posture_weight, velocity_limit_scale=config.joint_speed_scale,
                                 max_joint_speed=speed))
        self._task_list: list[FrameTask] | None = None  # the IK's tasks, set anew each frame (`_tasks`)
        self._default_pull = config.posture_weight * DEFAULT_JOINT_POS  # the posture term's constant part
        self.stats = RetargetStats()
        self._reset_motion()

    # -- set-up --------------------------------------------------------------------------------------

    @property
    def joint_speed_bound(self) -> np.ndarray:
        """rad/s each joint (SDK order) may move between frames; inf where `velocity_limits` is off."""
        return self._ik.velocity_bound if self.config.velocity_limits else np.full(len(JOINT_NAMES), np.inf)

    def _bind(self, names: tuple[str, ...]) -> None:
        self.skeleton = get_skeleton(self._skeleton_arg, names)
        self._names = names
        self._kp_index = self.skeleton.keypoint_indices(names)
        have = self._kp_index >= 0
        self._kp_have = have
        # where the rig has every key point, one gather builds a frame's key points
        self._kp_all = self._kp_index if have.all() else None

    def _reset_motion(self) -> None:
        self._builder: TargetBuilder | None = None
        self._state: IKState | None = None
        self._state_before: IKState | None = None  # the solution before `_state`, and the time step between them
        self._last_dt: float | None = None
        self._last: ReferenceFrame | None = None
        self._last_time: float | None = None
        self._last_kp: np.ndarray | None = None
        self.last_targets: Targets | None = None

    def reset(self) -> None:
        """Forget the motion (and a calibration measured from the stream); the next frame starts afresh."""
        self.calibration = self._given_calibration
        self._reset_motion()

    def recalibrate(self) -> None:
        """Measure the operator again on the next pushed frame (the motion continues from where it is)."""
        self.calibration = None
        self._builder = None

    # -- per frame -------------------------------------------------------------------------------------

    def keypoints_of(self, frame: np.ndarray | HumanFrame) -> np.ndarray:
        """Canonical key points (K, 3) of a pushed frame, NaN where missing or marked invalid."""
        if isinstance(frame, HumanFrame):
            if self._names != frame.joint_names:
                self._bind(frame.joint_names)
            positions = np.asarray(frame.positions, dtype=np.float64)
            valid = frame.valid
        else:
            if self._names is None:
                raise RetargetInputError("positions pushed as an array need joint_names (give them to StreamingRetargeter)")
            positions = np.asarray(frame, dtype=np.float64)
            valid = None
        if positions.shape != (len(self._names), 3):
            raise RetargetInputError(f"positions have shape {positions.shape}, expected ({len(self._names)}, 3) for the joint names")
        have = self._kp_have
        if self._kp_all is not None:
            k = positions[self._kp_all]
        else:
            k = np.full((NUM_KEYPOINTS, 3), np.nan)
            k[have] = positions[self._kp_index[have]]
        if valid is not None:
            invalid = ~np.asarray(valid, dtype=bool)
            k[have & invalid[np.maximum(self._kp_index, 0)]] = np.nan
        return k

    def push(self, frame: np.ndarray | HumanFrame, timestamp: float) -> ReferenceFrame:
        """The G1 reference for one human frame taken at `timestamp` (s, increasing).

        Before calibration an unusable frame raises `RetargetInputError`; afterwards bad frames are
        counted in `stats.dropped` and the last good reference is returned, so a control loop never stops.
        """
        return self._push(frame, timestamp, reference=True)

    def _push(self, frame: np.ndarray | HumanFrame, timestamp: float, *, reference: bool):
        """`push`; with `reference=False` (offline retargeting) the solved `IKState` instead of a `ReferenceFrame`:
        no body poses, velocities or floor shift (`retarget` shifts the whole clip at once)."""
        timestamp = float(timestamp)
        try:
            k = self.keypoints_of(frame)
        except RetargetInputError:
            if self._last is None:
                raise
            self.stats.dropped += 1
            return self._last
        if self._last is not None and not (np.isfinite(timestamp) and timestamp > self._last_time):
            self.stats.dropped += 1
            return self._last
        k = self._hold_missing(k)
        if k is None:
            if self._last is None:
                missing = [kp for kp in REQUIRED_KEYPOINTS if not np.all(np.isfinite(self.keypoints_of(frame)[KP[kp]]))]
                raise RetargetInputError(f"frame lacks key points {missing} and there is no earlier frame to hold")
            self.stats.dropped += 1
            return self._last
        if self._builder is None:
            if self.calibration is None:
                try:
                    self.calibration = calibrate(k)
                except CalibrationError as exc:
                    if self._last is None:
                        raise RetargetInputError(str(exc)) from exc
                    self.stats.dropped += 1
                    return self._last
            self._builder = TargetBuilder(self.calibration, pelvis_tilt_share=self.config.pelvis_tilt_share,
                                          contact=self.config.contact, feet=self.config.feet)
        dt = None if self._last_time is None else timestamp - self._last_time
        targets = self._builder.build(k, dt)
        state = self._solve(targets, dt)  # the next frame starts from here; the floor shift is the output's alone
        ref = self._reference(*self._on_floor(state, targets), timestamp, dt) if reference else state
        self._state_before, self._last_dt = self._state, dt
        self._state, self._last, self._last_time, self._last_kp = state, ref, timestamp, k
        self.last_targets = targets
        self.stats.frames += 1
        return ref

    def _hold_missing(self, k: np.ndarray) -> np.ndarray | None:
        if np.isfinite(k[_REQUIRED]).all():
            return k
        bad = ~np.all(np.isfinite(k), axis=1)
        required = _REQUIRED
        if self._last_kp is None or bad[required].sum() > len(required) // 2:
            return None  # nothing earlier to hold, or too little of the body seen to be this instant's pose
        fill = bad & np.all(np.isfinite(self._last_kp), axis=1)
        k = k.copy()
        k[fill] = self._last_kp[fill]
        self.stats.held_keypoints += int(fill.sum())
        return k if np.all(np.isfinite(k[required])) else None

    def _tasks(self, t: Targets) -> list[FrameTask]:
        w = self.config.weights
        pos, ori = t.positions, t.orientations
        tasks = self._task_list
        if tasks is None:  # made once: each frame sets its targets and the feet's weights
            tasks = [FrameTask("pelvis", None, None, w.pelvis_position, w.pelvis_orientation),
                     FrameTask("torso_link", None, None, 0.0, w.torso_orientation)]
            tasks += [FrameTask(foot) for foot in FEET]
            for side in ("left", "right"):
                tasks.append(FrameTask(f"{side}_knee_link", None, None, w.knee, 0.0, joints=_LEG[side]))
                tasks.append(FrameTask(f"{side}_shoulder_roll_link", None, None, w.shoulder, 0.0, joints=_WAIST))
                tasks.append(FrameTask(f"{side}_elbow_link", None, None, w.elbow, 0.0, joints=_ARM[side]))
                tasks.append(FrameTask(f"{side}_wrist_yaw_link", None, None, w.wrist, 0.0, joints=_ARM[side]))
            self._task_list = tasks
        for task in tasks:  # a link without a position (orientation) target this frame: None, ignored by the IK
            task.position = pos.get(task.frame)
            task.orientation = ori.get(task.frame)
        for f, c in enumerate(t.contact.tolist()):
            foot = tasks[2 + f]
            foot.position_weight = w.ankle + c * (w.ankle_planted - w.ankle)
            foot.orientation_weight = w.foot_orientation + c * (w.foot_orientation_planted - w.foot_orientation)
        return tasks

    def _solve(self, targets: Targets, dt: float | None) -> IKState:
        tasks = self._tasks(targets)
        if self._state is None:
            init = IKState(root_pos=targets.positions["pelvis"].copy(), root_quat=rot.yaw_to_quat(np.array(targets.heading)))
            return self._ik.solve(tasks, init, iterations=self.config.first_frame_iterations)
        cfg = self.config
        limit_dt = dt if cfg.velocity_limits else None
        w = cfg.posture_weight + cfg.smoothness_weight
        posture = (self._default_pull + cfg.smoothness_weight * self._state.joint_pos) / w
        root_step = None
        if dt and cfg.root_catch_up_speed is not None and self.last_targets is not None:
            # the root moves with the scaled human pelvis, and at most root_catch_up_speed faster
            root_step = (targets.positions["pelvis"] - self.last_targets.positions["pelvis"], cfg.root_catch_up_speed * dt)
        return self._ik.solve(tasks, self._state, dt=limit_dt, iterations=cfg.iterations, posture=posture, posture_weight=w,
                              guess=self._predict(dt) if cfg.extrapolate else None, root_step=root_step)

    def _predict(self, dt: float | None) -> IKState | None:
        """The last two solutions' root position and joints carried on at their velocity for `dt` (the root's
        orientation kept): where this frame's IK starts."""
        prev, before, prev_dt = self._state, self._state_before, self._last_dt
        if before is None or not dt or not prev_dt:
            return None
        r = dt / prev_dt
        return IKState(prev.root_pos + r * (prev.root_pos - before.root_pos), prev.root_quat,
                       prev.joint_pos + r * (prev.joint_pos - before.joint_pos))

    def _on_floor(self, state: IKState, targets: Targets) -> tuple[IKState, np.ndarray, np.ndarray]:
        """The state shifted vertically onto the floor (`floor_shift`), and its 30 body positions and orientations."""
        body_pos, body_quat, body_rot = self._ik.link_poses(state)
        # each foot's lowest sole point: its ankle-roll link's height less how far below it the sole reaches
        sole = np.array([body_pos[f, 2] - sole_on_floor(body_rot[f])[0] for f in _FEET_IDX.tolist()])
        dz = float(floor_shift(sole, targets.contact))
        if dz != 0.0:
            state = IKState(state.root_pos + np.array([0.0, 0.0, dz]), state.root_quat, state.joint_pos)
            body_pos[:, 2] += dz
        return state, body_pos, body_quat

    def _reference(self, s: IKState, body_pos: np.ndarray, body_quat: np.ndarray, time: float, dt: float | None) -> ReferenceFrame:
        prev = self._last
        if prev is None or not dt:
            zeros3 = np.zeros(3)
            return ReferenceFrame(time, s.root_pos, s.root_quat, s.joint_pos, np.zeros(29), zeros3, zeros3.copy(),
                                  body_pos, body_quat, np.zeros((30, 3)), np.zeros((30, 3)))
        root_quat = s.root_quat if float(s.root_quat @ prev.root_quat) >= 0 else -s.root_quat
        body_lin_vel = (body_pos - prev.body_pos) / dt
        body_ang_vel = _angular_velocity(body_quat, prev.body_quat, dt)
        return ReferenceFrame(
            time=time,
            root_pos=s.root_pos,
            root_quat=root_quat,
            joint_pos=s.joint_pos,
            joint_vel=(s.joint_pos - prev.joint_pos) / dt,
            root_lin_vel=body_lin_vel[_ROOT].copy(),  # the root link is a body too
            root_ang_vel=body_ang_vel[_ROOT].copy(),
            body_pos=body_pos,
            body_quat=body_quat,
            body_lin_vel=body_lin_vel,
            body_ang_vel=body_ang_vel,
        )


@dataclass
class RetargetResult:
    """An offline retargeting: the clip, the scaled human targets it chased, contact weights, the calibration."""

    clip: MotionClip
    targets: dict[str, np.ndarray]  # G1 link -> (T, 3) scaled human position
    contact: np.ndarray  # (T, 2)
    calibration: Calibration
    human_hips: np.ndarray  # (T, 3) the human's mid-hip (m, unscaled) at each clip frame
    joint_speed_bound: np.ndarray  # (29,) rad/s the IK held each joint to

    def end_effector_error(self) -> dict[str, dict[str, float]]:
        """Per link, mean and max distance (m) between the robot's link and the scaled human's target."""
        out = {}
        for link, target in self.targets.items():
            reached = self.clip.body_pos[:, BODY_INDEX[link]]
            err = np.linalg.norm(reached - target, axis=1)
            out[link] = {"mean": float(err.mean()), "max": float(err.max())}
        return out

    def bound_active(self) -> np.ndarray:
        """(T,) frames whose step from the previous frame has some joint at its speed bound (the first: False)."""
        clip = self.clip
        step = np.abs(np.diff(clip.joint_pos, axis=0))
        active = (step >= self.joint_speed_bound * clip.dt * (1 - 1e-6)).any(axis=1)
        return np.concatenate([[False], active])


def retarget(
    motion: HumanMotion,
    *,
    fps: float = 50.0,
    calibrate_on: int | None = 0,
    calibration: Calibration | None = None,
    config: RetargetConfig = OFFLINE_CONFIG,
    skip_reference_pose: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> RetargetResult:
    """Retarget a whole human motion to a G1 `MotionClip` at `fps`.

    The operator is measured on frame `calibrate_on` of `motion` (None: no calibration, human metres
    as they are), unless a `calibration` is given. With `skip_reference_pose`, leading frames that are
    a separate reference pose (the T-pose CMU files open with) calibrate but are left out of the clip.
    """
    if calibration is None and calibrate_on is not None:
        if not -motion.num_frames <= calibrate_on < motion.num_frames:
            raise ValueError(f"calibration frame {calibrate_on} is outside the motion's {motion.num_frames} frames")
        try:
            calibration = calibrate(motion.keypoints()[calibrate_on])
        except CalibrationError as exc:
            raise RetargetInputError(f"{motion.name}: frame {calibrate_on}: {exc}") from exc
    skipped = motion.leading_reference_frames() if skip_reference_pose else 0
    human = motion[skipped:] if skipped else motion
    human = human.resample(fps) if abs(human.fps - fps) > 1e-9 else human
    streamer = StreamingRetargeter(human.joint_names, skeleton=human.skeleton, calibration=calibration,
                                   calibrate=calibration is not None, config=config)
    T = human.num_frames
    root_pos, root_quat, joint_pos = np.empty((T, 3)), np.empty((T, 4)), np.empty((T, 29))
    contact = np.empty((T, 2))
    targets: dict[str, np.ndarray] = {}
    for i in range(T):
        s = streamer._push(human.positions[i], i / fps, reference=False)
        quat = s.root_quat if i == 0 or float(s.root_quat @ root_quat[i - 1]) >= 0 else -s.root_quat
        root_pos[i], root_quat[i], joint_pos[i] = s.root_pos, quat, s.joint_pos
        t = streamer.last_targets
        contact[i] = t.contact
        for link, p in t.positions.items():
            targets.setdefault(link, np.empty((T, 3)))[i] = p
        if progress is not None:
            progress(i + 1, T)
    # the floor shift of every frame at once, from the feet's batched forward kinematics (what `push` does per frame)
    feet_pos, feet_quat = g1_kinematics().fk(root_pos, root_quat, joint_pos, FEET)
    root_pos[:, 2] += floor_shift(lowest_sole_points(feet_pos, feet_quat), contact)
    cal = streamer.calibration
    meta = {
        "retargeted_from": motion.source,
        "skeleton": human.skeleton.name,
        "human_fps": motion.fps,
        "calibration": cal.summary(),
        "calibrated": calibration is not None,
        "skipped_reference_frames": skipped,
        "max_joint_speed": config.max_joint_speed if config.velocity_limits else None,
        "joint_speed_scale": config.joint_speed_scale if config.velocity_limits else None,
    }
    clip = MotionClip(fps=fps, root_pos=root_pos, root_quat=root_quat, joint_pos=joint_pos, name=motion.name,
                      source=f"retargeted:{motion.source}", meta=meta)
    hips = human.keypoints()[:, [KP["left_hip"], KP["right_hip"]]].mean(axis=1)
    return RetargetResult(clip, targets, contact, cal, hips, streamer.joint_speed_bound.copy())
