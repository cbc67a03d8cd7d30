"""The loop kernel on the simulated G1: each latency stage times its own step, observers see every tick, the error policy."""

from __future__ import annotations

import time

import numpy as np
import pytest

from omniclone.controller.base import JointReplayController
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS
from omniclone.runtime.clock import monotonic_ns
from omniclone.runtime.loop import ControllerErrorPolicy, ControllerFault, LoopKernel, TickRecord
from omniclone.runtime.rate import Tick
from omniclone.runtime.safety import TargetLimits
from omniclone.runtime.sim_backend import SimBackend
from omniclone.runtime.reference import standing_frame

SLOW_S = 0.006


class StandingReference:
    """A provider that asks for the standing pose every tick."""

    mode = "tracking"

    def begin(self, state, hands, horizon):
        self.frame = standing_frame(state, 0.0)
        return [self.frame] * (horizon + 1)

    def reference(self, tick, state, hands, horizon):
        return [self.frame] * (horizon + 1)

    def restart_controller(self):
        return False

    def finish(self, record):
        pass


class SlowController(JointReplayController):
    def act(self, state, reference):
        time.sleep(SLOW_S)
        return super().act(state, reference)


class SlowLimits(TargetLimits):
    def apply(self, targets, joint_pos, joint_vel=None):
        time.sleep(SLOW_S)
        return super().apply(targets, joint_pos, joint_vel)


class StillRobot:
    """A back-end that costs nothing: the standing G1, targets taken and dropped (the stage test times the kernel, not physics)."""

    camera = None
    camera_shape = (0, 0, 3)

    def __init__(self, state) -> None:
        self.state = state
        self.written = 0

    def connect(self) -> None: ...

    def disconnect(self) -> None: ...

    def read_state(self):
        return self.state

    def read_hands(self):
        return np.zeros(12)

    def write_targets(self, targets) -> None:
        self.written += 1

    def stats(self):
        return {}


class FailingController(JointReplayController):
    def act(self, state, reference):
        raise RuntimeError("no policy today")


@pytest.fixture
def backend():
    b = SimBackend(camera="none")
    b.connect()
    yield b
    b.disconnect()


def _ticks(kernel: LoopKernel, n: int) -> list[TickRecord]:
    kernel.prime()
    out = []
    for k in range(n):
        now = monotonic_ns()
        out.append(kernel.tick(Tick(k, now, now, 0)))
    return out


def _median_ms(records: list[TickRecord]) -> dict[str, float]:
    return {k: float(np.median([r.stages_ns[k] for r in records])) / 1e6 for k in records[0].stages_ns}


@pytest.mark.realtime
@pytest.mark.parametrize("slow", ["policy", "limits"])
def test_a_slowed_stage_shows_up_in_that_stage_only(backend, slow):
    controller = SlowController() if slow == "policy" else JointReplayController()
    limits = SlowLimits() if slow == "limits" else TargetLimits()
    robot = StillRobot(backend.read_state())
    median = _median_ms(_ticks(LoopKernel(robot, controller, StandingReference(), limits), 15))
    assert robot.written == 15
    assert median[slow] >= SLOW_S * 1e3
    for stage, ms in median.items():
        if stage != slow:
            assert ms < 0.5 * SLOW_S * 1e3, (stage, median)


def test_observers_get_every_tick_with_state_window_targets_and_stages(backend):
    seen: list[TickRecord] = []
    kernel = LoopKernel(backend, JointReplayController(), StandingReference(), TargetLimits(), observers=[seen.append])
    records = _ticks(kernel, 5)
    assert seen == records and [r.tick.index for r in seen] == [0, 1, 2, 3, 4]
    r = seen[-1]
    assert r.mode == "tracking" and r.error is None and len(r.window) == 1
    np.testing.assert_allclose(r.action.joint_targets, DEFAULT_JOINT_POS)
    assert r.targets.joints.shape == (29,) and r.targets.head.shape == (2,) and r.targets.hands.shape == (12,)
    assert set(r.stages_ns) == {"read", "reference", "policy", "limits", "write"} and all(v >= 0 for v in r.stages_ns.values())
    assert r.state.time == pytest.approx(backend.sim.time - 0.02)  # read before this tick's write stepped the physics


def test_a_failing_controller_holds_the_last_targets_and_faults_only_when_told(backend):
    kernel = LoopKernel(backend, FailingController(), StandingReference(), TargetLimits())
    start = kernel.prime()
    records = [kernel.tick(Tick(k, monotonic_ns(), monotonic_ns(), 0)) for k in range(8)]
    assert all(r.error == "RuntimeError('no policy today')" for r in records)
    for r in records:  # held: the pose the robot had when the loop started
        np.testing.assert_array_equal(r.targets.joints, start.joint_pos)
    assert kernel.errors.errors == 8
    faulting = LoopKernel(backend, FailingController(), StandingReference(), TargetLimits(), errors=ControllerErrorPolicy(fault_after=3))
    faulting.prime()
    for k in range(2):
        faulting.tick(Tick(k, monotonic_ns(), monotonic_ns(), 0))
    with pytest.raises(ControllerFault, match="3 consecutive controller errors.*no policy today"):
        faulting.tick(Tick(2, monotonic_ns(), monotonic_ns(), 0))
