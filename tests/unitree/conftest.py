"""Fixtures of the DDS tests: every test gets its own DDS domain on the loopback interface only."""

import os
import socket
import time
from types import SimpleNamespace

import numpy as np
import pytest

from omniclone.embodiment.timing import POLICY_DT

_next = [100 + (os.getpid() * 7) % 100]


def _discovery_port_free(domain_id: int) -> bool:
    """Whether the domain's DDS discovery port (7400 + 250 d, the RTPS default) is unbound on this machine."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind(("0.0.0.0", 7400 + 250 * domain_id))
        except OSError:
            return False
    return True


@pytest.fixture
def domain_id() -> int:
    """A DDS domain id no other test, and no concurrent run on this machine, is using: no cross-talk on lo."""
    for _ in range(130):
        _next[0] = 100 + (_next[0] - 99) % 130
        if _discovery_port_free(_next[0]):
            return _next[0]
    raise RuntimeError("no free DDS domain in 100..229 on this machine")


def targets(joints) -> SimpleNamespace:
    """What the robot's control loop hands a back-end (`runtime.safety.Targets`): joints, head, hands."""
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
