"""Batched teachers for distillation on the MuJoCo C back-end: TWIST2, or an exported OmniClone tracker.

A teacher labels every state the envs visit with the raw action it would take there, in its own
actuation model (the envs run in it, and the student inherits it). Specs:
    twist2:FILE.onnx[?drift=GAIN&lookahead=K&speed=S]   TWIST2 (drift: OmniClone's drift correction, 1/s; speed: its velocity feed-forward)
    tracker:FILE.onnx | FILE.pt                  an OmniClone teacher or student (a .pt is exported first)
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np

from omniclone.controller.observations import build_observation
from omniclone.embodiment.actuation import ActuationModel
from omniclone.embodiment.g1 import NUM_JOINTS
from omniclone.train.mujoco_env import MujocoTrackingEnv


class BatchedTeacher(Protocol):
    actuation: ActuationModel
    description: str

    def reset(self, envs: np.ndarray) -> None: ...

    def act(self, env: MujocoTrackingEnv) -> np.ndarray: ...

    def applied(self, actions: np.ndarray) -> None: ...


class Twist2Teacher:
    """TWIST2 on the env batch, shown the reference `lookahead` steps ahead, optionally drift-corrected."""

    def __init__(self, path: str | Path, batch: int, drift: float = 0.0, lookahead: int = 1, speed: float = 1.0) -> None:
        from omniclone.controller.twist2 import TWIST2_ACTUATION, Twist2Policy

        self.policy = Twist2Policy(path, batch=batch, threads=1)
        self.actuation = TWIST2_ACTUATION
        self.drift = float(drift)
        self.lookahead = int(lookahead)
        self.speed = float(speed)
        self.description = f"twist2 ({Path(path).name}, drift correction {self.drift:g}/s, lookahead {self.lookahead}" + (
            f", speed x{self.speed:g})" if self.speed != 1.0 else ")")

    def reset(self, envs: np.ndarray) -> None:
        self.policy.reset(envs)

    def act(self, env: MujocoTrackingEnv) -> np.ndarray:
        from omniclone.controller.twist2 import reference_mimic

        lib, g = env.lib, env.frame_indices(self.lookahead)
        robot = env.robot_inputs()
        mimic = reference_mimic(lib.root_pos[g], lib.root_quat[g], lib.root_lin_vel[g], lib.root_ang_vel[g], lib.joint_pos[g],
                                robot.root_pos, robot.root_quat, self.drift, self.speed)
        obs = self.policy.observation(mimic, robot.root_quat, env.root_ang_vel_body(), robot.joint_pos, robot.joint_vel)
        return self.policy.act(obs)

    def applied(self, actions: np.ndarray) -> None:
        self.policy.last_action = np.clip(actions, -self.actuation.action_clip, self.actuation.action_clip)


class TrackerTeacher:
    """An exported OmniClone tracker (teacher or student ONNX) on the env batch."""

    def __init__(self, path: str | Path, batch: int) -> None:
        from omniclone.controller.onnx_policy import OnnxPolicy

        self.policy = OnnxPolicy(path, threads=1)
        self.actuation = self.policy.actuation
        self.last_action = np.zeros((batch, NUM_JOINTS))
        self.description = f"tracker ({Path(path).name}, {self.policy.kind})"

    def reset(self, envs: np.ndarray) -> None:
        self.last_action[envs] = 0.0

    def act(self, env: MujocoTrackingEnv) -> np.ndarray:
        obs = build_observation(self.policy.layout, env.robot_inputs(), env.reference_window(), self.last_action)
        return np.asarray(self.policy(obs.astype(np.float32)), dtype=np.float64)

    def applied(self, actions: np.ndarray) -> None:
        self.last_action = actions.copy()


TEACHER_KINDS = ("twist2", "tracker")


def parse_teacher_spec(spec: str) -> tuple[str, Path, dict]:
    """(kind, file, options) of a teacher: a policy spec of `controller.spec` naming twist2 or tracker (a bare file is a tracker)."""
    from omniclone.controller.spec import ControllerSpecError, parse_controller_spec

    body = spec.partition("?")[0]
    text = spec if body.partition(":")[0] in TEACHER_KINDS or Path(body).suffix == ".onnx" else f"tracker:{spec}"
    try:
        parsed = parse_controller_spec(text)
    except ControllerSpecError as exc:
        raise ValueError(f"teacher {spec!r}: {exc}") from None
    if parsed.kind not in TEACHER_KINDS:
        raise ValueError(f"teacher {spec!r}: expected twist2:FILE.onnx[?drift=G&speed=S] or tracker:FILE(.onnx|.pt)")
    return parsed.kind, Path(parsed.path), parsed.options


def build_teacher(spec: str, batch: int, work_dir: Path) -> BatchedTeacher:
    """A batched teacher from its spec (a .pt tracker checkpoint is exported to ONNX under work_dir first)."""
    kind, path, options = parse_teacher_spec(spec)
    if kind == "twist2":
        return Twist2Teacher(path, batch, drift=float(options.get("drift", 0.0)), lookahead=int(options.get("lookahead", 1)),
                             speed=float(options.get("speed", 1.0)))
    if path.suffix == ".pt":
        from omniclone.train.evaluate import export_checkpoint_onnx

        onnx_path = work_dir / f"teacher_{path.stem}.onnx"
        export_checkpoint_onnx(path, onnx_path)
        path = onnx_path
    return TrackerTeacher(path, batch)
