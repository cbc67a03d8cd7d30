"""The scripted operator: a `TaskPlan` realised frame by frame, with a human operator's visual feedback.

A person teleoperating a pick-and-place watches the robot's hand and corrects their own hand until
the robot's hand is where it must be. The operator does the same: offsets on its own right-wrist
target, position and orientation, follow the robot's tracking error of that wrist, and it re-solves
the whole-body IK of OmniBench's generator (`bench.motiongen.realise.frame_tasks`) every frame, warm
started from the previous frame, on the root trajectory the offline realisation balanced. (The
orientation matters: a hand pitched 9 degrees down puts its fingertips 3 cm lower, into the table.)
"""

from __future__ import annotations

import numpy as np

from omniclone import rotations as rot
from omniclone.bench.motiongen.curves import min_jerk
from omniclone.bench.motiongen.realise import Realiser, frame_tasks
from omniclone.embodiment import head as H
from omniclone.embodiment.bodies import BODY_INDEX, HANDS
from omniclone.embodiment.frame_kinematics import FrameKinematics
from omniclone.embodiment.g1 import NUM_JOINTS
from omniclone.embodiment.task_layout import TaskLayout
from omniclone.motion.frame import ReferenceFrame
from omniclone.retarget.ik import IKState
from omniclone.runtime.reference import estimate_velocities
from omniclone.tasks.grasp import home_wrists, right_hand_grasp
from omniclone.tasks.plan import RIGHT, TaskPlan, plan_task

FEEDBACK_GAIN: float = 3.0  # 1/s: the offset follows the tracking error with a 0.33 s time constant
MAX_CORRECTION: float = 0.2  # m the operator shifts its own wrist target at most (the tracker errs most in a deep squat)
MAX_ROTATION_CORRECTION: float = 0.5  # rad the operator turns its own wrist target at most
IK_ITERATIONS: int = 3
HEAD_PITCH_TASK: float = -0.7  # rad: the operator looks down at the work surface
SENT_MEMORY: int = 50  # frames of sent wrists kept for the feedback (a second at 50 Hz)
# Like a person at the controls, the operator waits at the end of these phases until what it watches is where
# the plan wants it (metres), for at most the given seconds, before it goes on: "wrist" is the robot's right
# wrist against the planned one (before the hand closes), "cube" the held cube's horizontal distance from its
# planned place (before it is set down).
GATES: dict[str, tuple[str, float, float]] = {"settle_grasp": ("wrist", 0.01, 1.5), "hover": ("cube", 0.01, 1.5)}
# A grasp that did not take: when the lift ends with the cube still on its support (its height within
# ON_SUPPORT_TOLERANCE of where it stood, where a held cube has risen with the hand, and within REGRASP_REACH of
# that place), the operator does what a person at the controls does and tries again: it runs its plan backwards
# to the start of the approach (the hand lowers, opens and backs off along the path it came), moves its grasp to
# where the cube now is, and comes in again, at most MAX_REGRASPS times per episode.
MAX_REGRASPS: int = 1
ON_SUPPORT_TOLERANCE: float = 0.01  # m
REGRASP_REACH: float = 0.10  # m, horizontal
_RIGHT_WRIST = BODY_INDEX[HANDS[RIGHT]]


class ScriptedOperator:
    """Produces the operator's reference frame k of a plan; `observe` feeds it the robot's measured right wrist (world)."""

    def __init__(self, plan: TaskPlan, realiser: Realiser | None = None, kinematics: FrameKinematics | None = None,
                 gain: float = FEEDBACK_GAIN, max_correction: float = MAX_CORRECTION) -> None:
        self.plan = plan
        self.realiser = realiser if realiser is not None else Realiser()
        self.kinematics = kinematics if kinematics is not None else FrameKinematics()
        self.gain = gain
        self.max_correction = max_correction
        offline = self.realiser.realise(plan.targets)
        self.root_pos = offline.clip.root_pos
        self.offline_joints = offline.clip.joint_pos
        self.fps = plan.targets.fps
        by_name = {p.name: p for p in plan.phases}
        self._approach_start = int(round(by_name["approach"].start * self.fps))
        self._lift_end = int(round(by_name["lift"].end * self.fps)) - 1
        self._carry = (by_name["carry"].start, by_name["carry"].end)
        self._regrasp_length = 2 * (self._lift_end - self._approach_start)  # frames: back to the approach and forward again
        self.reset()

    @property
    def num_frames(self) -> int:
        return self.plan.targets.num_frames

    @property
    def done(self) -> bool:
        """Whether the newest frame is the plan's last (the operator has nothing more to do)."""
        return self.index >= self.num_frames - 1

    @property
    def max_frames(self) -> int:
        """Frames the plan takes at most: its own length, every gate's longest wait on every pass, and the re-grasps."""
        waits = sum(int(round(wait * self.fps)) for _, _, wait in GATES.values())
        return self.num_frames + waits * (1 + MAX_REGRASPS) + MAX_REGRASPS * self._regrasp_length

    @property
    def regrasp_frames(self) -> int:
        """Frames the re-grasps added to the episode: each rewinds to the approach and comes forward again."""
        return self.regrasps * self._regrasp_length

    def reset(self) -> None:
        self.index = 0  # the plan frame the newest sent frame realises (the plan's clock, held at a gate)
        self.waited: dict[str, int] = {name: 0 for name in GATES}  # frames held at each gate, all passes
        self._pass_waited: dict[str, int] = {name: 0 for name in GATES}  # this pass's (a re-grasp waits afresh)
        self.regrasps = 0
        self.rewinding = False  # the clock runs backwards to the approach's start
        self.grasp_shift = np.zeros(3)  # world: where the cube moved to before a re-grasp, applied to the wrist until the carry
        self._shift_goal = np.zeros(3)
        self._cube: np.ndarray | None = None
        self._last_k = 0
        self._errors: dict[str, float] = {}  # the newest observation's "wrist" and "cube" errors against the plan
        self._gate_ends = {int(round(p.end * self.fps)) - 1: p.name for p in self.plan.phases if p.name in GATES}
        self.correction = np.zeros(3)
        self.rotation_correction = np.zeros(3)  # axis-angle (world) applied before the planned wrist orientation
        self._state: IKState | None = None
        self._previous: ReferenceFrame | None = None
        self._sent: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # frame -> the right wrist pose it asked for

    def observe(self, k: int, measured_wrist: np.ndarray, measured_quat: np.ndarray | None = None,
                object_pos: np.ndarray | None = None) -> None:
        """The robot's right wrist (world position, m; orientation w x y z) while it tracks frame `k`, and the cube.

        While the hand carries the cube the operator watches the cube instead of the hand: a cube that slipped in
        the grasp is brought to where the plan puts it, not just the wrist.

        The offset follows the robot's tracking error (the frame's wrist minus the measured one) with time
        constant 1 / gain: at rest the robot's wrist then lands on the planned one. Where the IK cannot reach
        the shifted target the offset does not wind up, since it follows the error of what was sent."""
        sent = self._sent.get(k)
        if sent is None:
            return
        sent_pos, sent_quat, i = sent
        measured_wrist = np.asarray(measured_wrist, dtype=np.float64)
        planned = self.plan.targets.hand_pos[i, RIGHT] + self._shift_weight(i) * self.grasp_shift
        self._errors["wrist"] = float(np.linalg.norm(planned - measured_wrist))
        error = sent_pos - measured_wrist
        if object_pos is not None:
            cube = self._cube = np.asarray(object_pos, dtype=np.float64)
            if self.plan.holding(i / self.fps) and not self.rewinding:
                cube_error = planned + self.plan.object_offset - cube
                self._errors["cube"] = float(np.linalg.norm(cube_error[:2]))  # where it will be set down; its height in the hand may differ
                error = error + self.plan.object_offset - (cube - measured_wrist)
        step = min(self.gain / self.fps, 1.0)
        self.grasp_shift += step * (self._shift_goal - self.grasp_shift)
        self.correction = np.clip(self.correction + step * (error - self.correction), -self.max_correction, self.max_correction)
        if measured_quat is not None:
            turn = rot.quat_to_axis_angle(rot.quat_mul(sent_quat, rot.quat_conj(np.asarray(measured_quat, dtype=np.float64))))
            c = self.rotation_correction + step * (turn - self.rotation_correction)
            angle = float(np.linalg.norm(c))
            self.rotation_correction = c if angle <= MAX_ROTATION_CORRECTION else c * (MAX_ROTATION_CORRECTION / angle)

    def _advance(self, k: int) -> int:
        """The plan frame for robot tick `k`: one further per new tick, except while a gate holds (and backwards
        during a re-grasp's rewind)."""
        for _ in range(max(k - self._last_k, 0)):
            if self.rewinding:
                self.index -= 1
                self.rewinding = self.index > self._approach_start
                continue
            gate = self._gate_ends.get(self.index)
            if gate is not None:
                what, tolerance, wait = GATES[gate]
                if self._errors.get(what, np.inf) > tolerance and self._pass_waited[gate] < int(round(wait * self.fps)):
                    self.waited[gate] += 1
                    self._pass_waited[gate] += 1
                    continue
            if self.index == self._lift_end and self._grasp_failed():
                self._begin_regrasp()
                self.index -= 1
                continue
            self.index = min(self.index + 1, self.num_frames - 1)
        self._last_k = max(self._last_k, k)
        return self.index

    def _grasp_failed(self) -> bool:
        """At the end of the lift: the cube stayed on its support, within reach of a second try (and one is left)."""
        if self._cube is None or self.regrasps >= MAX_REGRASPS:
            return False
        start = np.asarray(self.plan.layout.object_pos, dtype=np.float64)
        moved = float(np.linalg.norm(self._cube[:2] - start[:2]))
        return abs(self._cube[2] - start[2]) < ON_SUPPORT_TOLERANCE and moved < REGRASP_REACH

    def _begin_regrasp(self) -> None:
        """Rewind to the approach, with the grasp moved (horizontally) to the cube's new place and the gates re-armed."""
        self.regrasps += 1
        self.rewinding = True
        self._pass_waited = {name: 0 for name in GATES}
        shift = self._cube - np.asarray(self.plan.layout.object_pos, dtype=np.float64)
        self._shift_goal = np.array([shift[0], shift[1], 0.0])

    def _shift_weight(self, i: int) -> float:
        """How much of the re-grasp's shift the wrist target of plan frame i carries: all of it up to the carry, none after."""
        t0, t1 = self._carry
        return float(1.0 - min_jerk(np.array([(i / self.fps - t0) / (t1 - t0)]))[0])

    def frame(self, k: int) -> ReferenceFrame:
        """Reference frame for robot tick `k` (time k / fps): the plan's frame at the operator's clock (`index`),
        its wrist target shifted by the current correction. Ticks are asked for in order, each once."""
        tg = self.plan.targets
        i = self._advance(k)
        hands = tg.hand_pos[i].copy()
        hands[RIGHT] += self.correction + self._shift_weight(i) * self.grasp_shift
        quats = None
        if tg.hand_quat is not None:
            quats = tg.hand_quat[i].copy()
            quats[RIGHT] = rot.quat_mul(rot.axis_angle_to_quat(self.rotation_correction), quats[RIGHT])
        init = IKState(self.root_pos[i].copy(), tg.root_quat[i].copy(),
                       self.offline_joints[i].copy() if self._state is None else self._state.joint_pos)
        first = self._state is None
        self._state = self.realiser.ik.solve(
            frame_tasks(tg, i, hand_pos=hands, hand_quat=quats), init, dt=None if first else 1.0 / self.fps,
            iterations=IK_ITERATIONS * (4 if first else 1), posture=tg.posture[i], fix_root=True,
        )
        out = ReferenceFrame(
            time=k / self.fps, root_pos=self._state.root_pos.copy(), root_quat=self._state.root_quat.copy(),
            joint_pos=self._state.joint_pos.copy(), joint_vel=np.zeros(NUM_JOINTS), root_lin_vel=np.zeros(3),
            root_ang_vel=np.zeros(3), head_pos=np.array([H.HEAD_DEFAULT[0], HEAD_PITCH_TASK]),
            hand_pos=self.plan.closure[i].copy(),
        )
        self.kinematics.fill_bodies(out)
        self._sent[k] = (out.body_pos[_RIGHT_WRIST].copy(), out.body_quat[_RIGHT_WRIST].copy(), i)
        self._sent.pop(k - SENT_MEMORY, None)
        estimate_velocities(out, self._previous)
        self._previous = out
        return out


def operator_for(layout: TaskLayout, previous: ScriptedOperator | None = None) -> ScriptedOperator:
    """The scripted operator of `layout`'s episode: the right hand's power grasp from the default pose's wrists, realised
    (~2 s), with the IK solvers of a `previous` operator where one is given. Its `frame(0)` is where the episode begins."""
    return ScriptedOperator(plan_task(layout, right_hand_grasp(layout.object_edge), *home_wrists()),
                            realiser=previous.realiser if previous is not None else None,
                            kinematics=previous.kinematics if previous is not None else None)
