"""Human motion onto the G1, frame by frame (`StreamingRetargeter`) or a whole clip (`retarget`).

Per frame: human key points -> calibrated, floor-consistent G1 link targets (`targets.py`) ->
differential IK with joint and velocity limits warm-started from the previous frame (`ik.py`) ->
a vertical correction so a planted foot touches the floor and no sole goes below it -> a
`ReferenceFrame` with velocities and body poses. Offline retargeting runs the same steps with more
IK iterations per frame, so streaming equals offline up to the IK's convergence.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.bodies import BODY_INDEX, BODY_NAMES, FEET, ROOT_BODY
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS
from omniclone.motion.clip import MotionClip
from omniclone.motion.frame import ReferenceFrame
from omniclone.retarget.calibration import Calibration, CalibrationError, calibrate
from omniclone.retarget.feet import ContactThresholds, lowest_sole_points
from omniclone.retarget.human import HumanFrame, HumanMotion
from omniclone.retarget.ik import FrameTask, G1IK, IKConfig, IKState
from omniclone.retarget.skeleton import KP, NUM_KEYPOINTS, REQUIRED_KEYPOINTS, HumanSkeleton, get_skeleton
from omniclone.retarget.targets import FootConfig, Targets, TargetBuilder

_FEET_IDX = np.array([BODY_INDEX[f] for f in FEET])
_ROOT = BODY_INDEX[ROOT_BODY]
_BODIES = list(BODY_NAMES)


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


# rad/s, every joint. Faster human motion (punches, hop push-offs: 10-27 rad/s at elbows and ankles) is
# followed at this speed and caught up as soon as the human slows. Why this value:
# - the retargeting issue's bound for a smooth reference, < 0.3 rad between 30 Hz frames (9 rad/s),
#   less a margin for the 30 Hz resampling;
# - what trackers learn from: in Unitree's LAFAN1-G1 retargets (26 clips, 30 Hz) 99.6 % of joint-frames
#   move slower than 8.5 rad/s (p99 6.5, p99.9 11);
# - what the G1 follows: a position-only PD with mjlab's gains (kd = 2 zeta armature omega) spends kd * v
#   of torque on damping alone; at 8.5 rad/s that is 25-39 % of the effort limit of the hip, knee, waist,
#   ankle and arm motors, and 8.5 rad/s is 23-43 % of their no-load speeds (20-37 rad/s). (The 4010
#   wrist pitch/yaw motors, 5 N m against kd 1.07, top out at 4.7 rad/s under these gains whatever the
#   reference does.)
DEFAULT_MAX_JOINT_SPEED = 8.5


@dataclass(frozen=True)
class RetargetConfig:
    """How each frame is solved. The defaults serve live streaming; `OFFLINE_CONFIG` spends more IK iterations."""

    iterations: int = 2  # IK iterations per frame, warm started from the previous frame
    first_frame_iterations: int = 40  # the first frame starts from the default pose
    velocity_limits: bool = True  # the motors' velocity limits (and max_joint_speed) bound each frame's joint change
    max_joint_speed: float | None = DEFAULT_MAX_JOINT_SPEED  # rad/s, every joint; None: the motors' limits only
    posture_weight: float = 3e-3  # pull of free joints (wrists, arm twist at a straight elbow) to the default pose
    smoothness_weight: float = 1e-2  # pull of every joint towards its previous-frame angle (no sudden branch switches)
    pelvis_tilt_share: float = 0.5  # part of the trunk's tilt the pelvis takes (the waist takes the rest)
    weights: TaskWeights = field(default_factory=TaskWeights)
    contact: ContactThresholds = field(default_factory=ContactThresholds)
    feet: FootConfig = field(default_factory=FootConfig)


OFFLINE_CONFIG = RetargetConfig(iterations=6)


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
        self._ik = G1IK(IKConfig(posture_weight=config.posture_weight, max_joint_speed=speed))
        self.stats = RetargetStats()
        self._reset_motion()

    # -- set-up --------------------------------------------------------------------------------------

    def _bind(self, names: tuple[str, ...]) -> None:
        self.skeleton = get_skeleton(self._skeleton_arg, names)
        self._names = names
        self._kp_index = self.skeleton.keypoint_indices(names)

    def _reset_motion(self) -> None:
        self._builder: TargetBuilder | None = None
        self._state: IKState | None = None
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
        k = np.full((NUM_KEYPOINTS, 3), np.nan)
        have = self._kp_index >= 0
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
        state, body_pos, body_quat = self._on_floor(self._solve(targets, dt), targets)
        ref = self._reference(state, body_pos, body_quat, timestamp, dt)
        self._state, self._last, self._last_time, self._last_kp = state, ref, timestamp, k
        self.last_targets = targets
        self.stats.frames += 1
        return ref

    def _hold_missing(self, k: np.ndarray) -> np.ndarray | None:
        bad = ~np.all(np.isfinite(k), axis=1)
        required = np.array([KP[r] for r in REQUIRED_KEYPOINTS])
        if not bad[required].any():
            return k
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
        tasks = [
            FrameTask("pelvis", pos["pelvis"], ori["pelvis"], w.pelvis_position, w.pelvis_orientation),
            FrameTask("torso_link", None, ori["torso_link"], 0.0, w.torso_orientation),
        ]
        for f, foot in enumerate(FEET):
            c = float(t.contact[f])
            tasks.append(
                FrameTask(foot, pos[foot], ori[foot], w.ankle + c * (w.ankle_planted - w.ankle),
                          w.foot_orientation + c * (w.foot_orientation_planted - w.foot_orientation))
            )
        for side in ("left", "right"):
            tasks.append(FrameTask(f"{side}_knee_link", pos[f"{side}_knee_link"], None, w.knee, 0.0))
            tasks.append(FrameTask(f"{side}_shoulder_roll_link", pos[f"{side}_shoulder_roll_link"], None, w.shoulder, 0.0))
            tasks.append(FrameTask(f"{side}_elbow_link", pos[f"{side}_elbow_link"], None, w.elbow, 0.0))
            tasks.append(FrameTask(f"{side}_wrist_yaw_link", pos[f"{side}_wrist_yaw_link"], None, w.wrist, 0.0))
        return tasks

    def _solve(self, targets: Targets, dt: float | None) -> IKState:
        tasks = self._tasks(targets)
        if self._state is None:
            init = IKState(root_pos=targets.positions["pelvis"].copy(), root_quat=rot.yaw_to_quat(np.array(targets.heading)))
            return self._ik.solve(tasks, init, iterations=self.config.first_frame_iterations)
        cfg = self.config
        limit_dt = dt if cfg.velocity_limits else None
        w = cfg.posture_weight + cfg.smoothness_weight
        posture = (cfg.posture_weight * DEFAULT_JOINT_POS + cfg.smoothness_weight * self._state.joint_pos) / w
        return self._ik.solve(tasks, self._state, dt=limit_dt, iterations=cfg.iterations, posture=posture, posture_weight=w)

    def _on_floor(self, state: IKState, targets: Targets) -> tuple[IKState, np.ndarray, np.ndarray]:
        """Shift the robot vertically so the lowest planted sole touches the floor and no sole is below it.

        Returns the shifted state and its 30 body positions and orientations.
        """
        body_pos, body_quat = self._ik.frame_poses(state, _BODIES)
        sole = lowest_sole_points(body_pos[_FEET_IDX], body_quat[_FEET_IDX])
        planted = targets.contact > 0.5
        dz = -float(sole[planted].min()) if planted.any() else 0.0
        dz = max(dz, -float(sole.min()))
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
        body_ang_vel = rot.quat_to_axis_angle(rot.quat_mul(body_quat, rot.quat_conj(prev.body_quat))) / dt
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

    def end_effector_error(self) -> dict[str, dict[str, float]]:
        """Per link, mean and max distance (m) between the robot's link and the scaled human's target."""
        out = {}
        for link, target in self.targets.items():
            reached = self.clip.body_pos[:, BODY_INDEX[link]]
            err = np.linalg.norm(reached - target, axis=1)
            out[link] = {"mean": float(err.mean()), "max": float(err.max())}
        return out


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
        ref = streamer.push(human.positions[i], i / fps)
        root_pos[i], root_quat[i], joint_pos[i] = ref.root_pos, ref.root_quat, ref.joint_pos
        t = streamer.last_targets
        contact[i] = t.contact
        for link, p in t.positions.items():
            targets.setdefault(link, np.empty((T, 3)))[i] = p
        if progress is not None:
            progress(i + 1, T)
    cal = streamer.calibration
    meta = {
        "retargeted_from": motion.source,
        "skeleton": human.skeleton.name,
        "human_fps": motion.fps,
        "calibration": cal.summary(),
        "calibrated": calibration is not None,
        "skipped_reference_frames": skipped,
        "max_joint_speed": config.max_joint_speed if config.velocity_limits else None,
    }
    clip = MotionClip(fps=fps, root_pos=root_pos, root_quat=root_quat, joint_pos=joint_pos, name=motion.name,
                      source=f"retargeted:{motion.source}", meta=meta)
    return RetargetResult(clip, targets, contact, cal)
