"""Fixtures of the DDS tests: every test gets its own DDS domain on the loopback interface only."""

import os
import time
from types import SimpleNamespace

import numpy as np
import pytest

from omniclone.embodiment.timing import POLICY_DT

_next = [100 + (os.getpid() * 7) % 100]


@pytest.fixture
def domain_id() -> int:
    """A DDS domain id no other test (or concurrent run on this machine, likely) uses: no cross-talk on lo."""
    _next[0] = 100 + (_next[0] - 99) % 130
    return _next[0]


def targets(joints) -> SimpleNamespace:
    """What the robot's control loop hands a back-end (`collect.safety.Targets`): joints, head, hands."""
    return SimpleNamespace(joints=np.asarray(joints, dtype=np.float64), head=None, hands=None)


def run_50hz(backend, joint_targets, ticks: int) -> list:
    """Our own 50 Hz control loop: read the state, write targets row k, on a 20 ms wall-clock grid."""
    states = []
    due = time.perf_counter()
    for k in range(ticks):
        states.append(backend.read_state())
        backend.write_targets(targets(joint_targets(k)))
        due += POLICY_DT
        time.sleep(max(0.0, due - time.perf_counter()))
    return states


def wait_until(predicate, timeout: float, poll: float = 0.005) -> bool:
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        if predicate():
            return True
        time.sleep(poll)
    return predicate()
