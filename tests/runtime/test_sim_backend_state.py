"""The sim back-end reads its state right after each write (off the next tick's latency path): what the next tick
reads must be the sim's state then, and a pose reset between two ticks must not leave the old state behind."""

import numpy as np

from omniclone.embodiment import head as H
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS
from omniclone.embodiment.hands import HAND_DEFAULT
from omniclone.runtime.backend import BackendConfig, make_backend
from omniclone.runtime.safety import Targets
from tests.helpers import swaying_clip

FIELDS = ("time", "joint_pos", "joint_vel", "root_pos", "root_quat", "root_lin_vel", "root_ang_vel", "imu_quat", "imu_gyro",
          "joint_torque", "body_pos", "body_quat", "body_lin_vel", "body_ang_vel")


def _assert_same(a, b):
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_the_state_read_after_a_write_is_the_sim_state_and_a_reset_replaces_it():
    backend = make_backend(BackendConfig(camera="none"))
    backend.connect()
    try:
        bent = DEFAULT_JOINT_POS + 0.3
        for _ in range(3):
            backend.write_targets(Targets(bent, H.HEAD_DEFAULT.copy(), HAND_DEFAULT.copy()))
        read = backend.read_state()
        _assert_same(read, backend.sim.state())
        assert read.time > 0.05 and np.abs(read.joint_vel).max() > 0.1  # the robot moved towards the bent pose
        _assert_same(backend.read_state(), read)  # read twice with no write between: the same state
        frame = swaying_clip().frame(10)
        backend.write_targets(Targets(bent, H.HEAD_DEFAULT.copy(), HAND_DEFAULT.copy()))
        before = backend.sim.time
        backend.reset_pose(frame)  # between two ticks: the next read is the reset pose, one period on
        after = backend.read_state()
        _assert_same(after, backend.sim.state())
        np.testing.assert_allclose(after.joint_pos, frame.joint_pos, atol=1e-9)
        np.testing.assert_allclose(after.joint_vel, frame.joint_vel, atol=1e-9)
        assert abs(after.time - before - 0.02) < 1e-9
    finally:
        backend.disconnect()
