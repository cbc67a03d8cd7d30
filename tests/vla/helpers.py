"""Deterministic builders for the VLA tests: robot states, policies with known chunks, a tick-driven harness."""

from __future__ import annotations

import numpy as np

from omniclone.collect.layout import ACTION_NAMES, default_command
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT, NUM_JOINTS
from omniclone.embodiment.hands import HAND_DEFAULT
from omniclone.embodiment.state import RobotState
from omniclone.embodiment.timing import POLICY_DT
from omniclone.vla.action_space import ActionSpace
from omniclone.vla.executor import ChunkExecutor, ChunkResult, ExecutorConfig
from omniclone.vla.policy import PolicyObservation

STANDING = default_command().to_vector()  # 47 values, the default standing command
RAMP_JOINT = 15  # left_shoulder_pitch: free to move, far from its limits
RAMP_RATE = 0.25  # rad/s the ramp policy moves it


def standing_state(t: float = 0.0) -> RobotState:
    return RobotState(
        time=t, joint_pos=DEFAULT_JOINT_POS.copy(), joint_vel=np.zeros(NUM_JOINTS), root_pos=np.array([0.1, -0.2, DEFAULT_ROOT_HEIGHT]),
        root_quat=np.array([1.0, 0, 0, 0]), root_lin_vel=np.zeros(3), root_ang_vel=np.zeros(3),
        imu_quat=np.array([1.0, 0, 0, 0]), imu_gyro=np.zeros(3), head_pos=np.array([0.0, -0.5]),
    )


def ramp_value(tick: int) -> float:
    """Where the ramp policy puts RAMP_JOINT at a tick: a motion known in absolute time."""
    return DEFAULT_JOINT_POS[RAMP_JOINT] + RAMP_RATE * tick * POLICY_DT


def ramp_chunk(obs_tick: int, steps: int, offset: float = 0.0) -> np.ndarray:
    """(steps, 47): standing, RAMP_JOINT following ramp_value from obs_tick on (plus `offset`)."""
    chunk = np.repeat(STANDING[None], steps, 0)
    chunk[:, RAMP_JOINT] = [ramp_value(obs_tick + i) + offset for i in range(steps)]
    return chunk


class RampPolicy:
    """A `ChunkPolicy` predicting the ramp from each observation's tick, optionally slowed down."""

    description = "ramp test policy"
    action_names = ACTION_NAMES
    observation_offsets = (0,)
    needs_image = False

    def __init__(self, chunk_size: int = 16, sleep_s: float = 0.0, needs_image: bool = False) -> None:
        self.chunk_size = chunk_size
        self.needs_image = needs_image
        self.sleep_s = sleep_s
        self.calls = 0

    def predict_chunk(self, observation: PolicyObservation) -> np.ndarray:
        import time

        self.calls += 1
        if self.sleep_s:
            time.sleep(self.sleep_s)
        return ramp_chunk(observation.tick, self.chunk_size)

    def reset(self) -> None:
        pass

    def close(self) -> None:
        pass


class Harness:
    """Drives a ChunkExecutor tick by tick; a request made at tick r is answered at tick r + latency."""

    def __init__(self, config: ExecutorConfig, latency_ticks: int, make_chunk=None, horizon: int = 4) -> None:
        self.executor = ChunkExecutor(config, ActionSpace.full(), horizon)
        self.latency = latency_ticks
        self.make_chunk = make_chunk or (lambda seq, obs_tick: ramp_chunk(obs_tick, config.chunk))
        self.pending: list[tuple[int, int, int]] = []  # (due tick, seq, obs tick)
        self.windows: list[list] = []
        self.seq = 0
        self.executor.start(0, standing_state(), HAND_DEFAULT)

    def run(self, ticks: int, start: int = 0) -> None:
        ex = self.executor
        for k in range(start, start + ticks):
            state = standing_state(k * POLICY_DT)
            for item in [p for p in self.pending if p[0] <= k]:
                self.pending.remove(item)
                _, seq, obs_tick = item
                ex.receive(ChunkResult(seq, obs_tick, self.make_chunk(seq, obs_tick), self.latency * POLICY_DT), k)
            self.windows.append(ex.step(k, state))
            if ex.wants_request(k):
                ex.requested()
                self.pending.append((k + self.latency, self.seq, k))
                self.seq += 1

    def joint(self, j: int = RAMP_JOINT) -> np.ndarray:
        return np.array([w[0].joint_pos[j] for w in self.windows])
