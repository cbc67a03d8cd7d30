"""`TrackerController`: an exported tracker policy behind the `Controller` interface, at 50 Hz.

Every 50 Hz loop (teleop server, LeRobot robot, VLA bridge, OmniBench runner) can run a
checkpoint through this class: it builds the observation of the policy's kind from the
`RobotState` and the reference window, runs the ONNX policy, and turns raw actions into PD
targets in the policy's own actuation model (its default pose + action scale x action, from the
file's metadata; every runtime configures its PD from `controller.actuation`).
A non-finite policy output is counted and the last good targets are held.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

from omniclone.controller.base import TrackerAction
from omniclone.controller.observations import complete_bodies, observation_from_state, pack_frame
from omniclone.controller.onnx_policy import OnnxPolicy
from omniclone.embodiment.g1 import NUM_JOINTS
from omniclone.embodiment.state import RobotState
from omniclone.motion.frame import ReferenceFrame

DEFAULT_TRACKER_ASSET = "student.onnx"


class TrackerController:
    """Runs a tracker policy (teacher or student ONNX) as a `Controller`."""

    def __init__(self, policy: OnnxPolicy | str | Path) -> None:
        self.policy = policy if isinstance(policy, OnnxPolicy) else OnnxPolicy(policy)
        self.layout = self.policy.layout
        self.actuation = self.policy.actuation
        self.horizon = self.layout.horizon
        self.bad_outputs = 0  # policy outputs dropped for holding NaN/inf
        self._last_action = np.zeros(NUM_JOINTS)
        self._last_targets = self.actuation.default_joint_pos.copy()
        self._completed: dict[int, tuple[ReferenceFrame, ReferenceFrame]] = {}  # id -> (frame, frame with link poses)
        self._packed: dict[int, tuple[ReferenceFrame, np.ndarray]] = {}  # id -> (frame with link poses, its packed vector)

    def _with_bodies(self, reference: list[ReferenceFrame]) -> list[ReferenceFrame]:
        """The window with link poses, reusing the FK of frames seen in earlier steps (a window slides by one)."""
        out: list[ReferenceFrame | None] = []
        todo = []
        for i, f in enumerate(reference):
            hit = self._completed.get(id(f))
            if f.body_pos is not None and f.body_quat is not None:
                out.append(f)
            elif hit is not None and hit[0] is f:
                out.append(hit[1])
            else:
                out.append(None)
                todo.append(i)
        if todo:
            for i, done in zip(todo, complete_bodies([reference[i] for i in todo])):
                out[i] = done
                self._completed[id(reference[i])] = (reference[i], done)
            if len(self._completed) > 4 * (self.horizon + 1):
                live = {id(f) for f in reference}
                self._completed = {k: v for k, v in self._completed.items() if k in live}
        return out  # type: ignore[return-value]

    def _pack(self, frame: ReferenceFrame) -> np.ndarray:
        """`pack_frame`, once per frame object (the window's frames are reused from step to step)."""
        hit = self._packed.get(id(frame))
        if hit is not None and hit[0] is frame:
            return hit[1]
        if len(self._packed) > 4 * (self.horizon + 1):
            self._packed.clear()
        packed = pack_frame(frame)
        self._packed[id(frame)] = (frame, packed)
        return packed

    def reset(self, state: RobotState, reference: list[ReferenceFrame]) -> None:
        """Start an episode: no previous action, hold the current joint angles until the first `act`."""
        self._last_action = np.zeros(NUM_JOINTS)
        self._last_targets = np.asarray(state.joint_pos, dtype=np.float64).copy()

    def observation(self, state: RobotState, reference: list[ReferenceFrame]) -> np.ndarray:
        """The observation the policy sees for this state (float32, layout order)."""
        return observation_from_state(self.layout, state, self._with_bodies(reference), self._last_action, pack=self._pack)

    def act(self, state: RobotState, reference: list[ReferenceFrame]) -> TrackerAction:
        action = np.asarray(self.policy(self.observation(state, reference)), dtype=np.float64)
        frame = reference[0]
        if not np.all(np.isfinite(action)):
            self.bad_outputs += 1
            return TrackerAction(self._last_targets.copy(), raw_action=self._last_action.copy(), head_targets=frame.head_pos, hand_targets=frame.hand_pos)
        if self.actuation.action_clip is not None:
            action = np.clip(action, -self.actuation.action_clip, self.actuation.action_clip)
        targets = self.actuation.targets(action)
        self._last_action = action
        self._last_targets = targets
        return TrackerAction(targets, raw_action=action.copy(), head_targets=frame.head_pos, hand_targets=frame.hand_pos)


def default_tracker_path() -> Path:
    """The ONNX file of the default low-level controller shipped inside the package."""
    return Path(str(resources.files("omniclone.assets") / "tracker" / DEFAULT_TRACKER_ASSET))


def default_tracker() -> TrackerController:
    """The default low-level controller of the simulated robot: the student shipped with OmniClone."""
    path = default_tracker_path()
    if not path.is_file():
        raise FileNotFoundError(f"the default tracker is missing from the package ({path}); reinstall omniclone")
    return TrackerController(path)
