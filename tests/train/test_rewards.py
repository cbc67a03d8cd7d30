"""Each reward term on hand-made states: perfect tracking gives the maximum, a known error the known value."""

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from omniclone import rotations as rot  # noqa: E402
from omniclone.train import rewards as R  # noqa: E402
from omniclone.train.env_cfg import REWARD_TERMS  # noqa: E402


def t(x):
    return torch.tensor(np.asarray(x), dtype=torch.float32)


def test_weights_are_the_papers():
    w = {k: v[1] for k, v in REWARD_TERMS.items()}
    assert w["action_rate"] == -8.0 and w["contact_air_time"] == -100.0 and w["joint_acceleration"] == -1e-7
    assert w["joint_position_limits"] == -10.0 and w["joint_velocity_limits"] == -1.0 and w["action_limits"] == -1.0
    assert w["torso_position"] == w["torso_orientation"] == 0.5
    assert w["body_linear_velocity"] == w["body_angular_velocity"] == w["body_position"] == w["body_orientation"] == 1.0
    assert all(w[k] == 0.5 for k in ("ee_position", "ee_orientation", "ee_linear_velocity", "ee_angular_velocity"))


def test_position_kernel_perfect_and_known_error():
    ref = t([[0.0, 0.0, 0.8]])
    assert R.position_error_exp(ref, ref, 0.3).item() == pytest.approx(1.0)
    off = ref + t([[0.3, 0.0, 0.0]])
    assert R.position_error_exp(ref, off, 0.3).item() == pytest.approx(math.exp(-1.0), rel=1e-5)


def test_orientation_kernel_uses_the_rotation_angle():
    q = t([[1.0, 0.0, 0.0, 0.0]])
    assert R.orientation_error_exp(q, q, 0.4).item() == pytest.approx(1.0)
    q2 = t(rot.axis_angle_to_quat(np.array([[0.0, 0.0, 0.4]])))
    assert R.orientation_error_exp(q, q2, 0.4).item() == pytest.approx(math.exp(-1.0), rel=1e-4)
    assert R.orientation_error_exp(q, -q2, 0.4).item() == pytest.approx(math.exp(-1.0), rel=1e-4)  # q and -q alike


def test_body_kernels_average_squared_errors_over_bodies():
    ref = torch.zeros(1, 4, 3)
    robot = ref.clone()
    assert R.bodies_position_error_exp(ref, robot, 0.3).item() == pytest.approx(1.0)
    robot[0, 0, 0] = 0.6  # one body of four off by 0.6 m: mean squared error 0.09
    assert R.bodies_position_error_exp(ref, robot, 0.3).item() == pytest.approx(math.exp(-1.0), rel=1e-5)
    qa = torch.tensor([[[1.0, 0, 0, 0]] * 2])
    qb = qa.clone()
    qb[0, 1] = t(rot.axis_angle_to_quat(np.array([0.4 * math.sqrt(2), 0.0, 0.0])))
    assert R.bodies_orientation_error_exp(qa, qb, 0.4).item() == pytest.approx(math.exp(-1.0), rel=1e-4)


def test_action_rate_and_joint_acceleration():
    a = torch.zeros(2, 29)
    assert torch.all(R.action_rate(a, a) == 0)
    b = a.clone()
    b[0, :] = 0.5
    assert R.action_rate(b, a)[0].item() == pytest.approx(0.25)
    acc = torch.zeros(1, 29)
    acc[0, 3] = 100.0
    assert R.joint_acceleration(acc).item() == pytest.approx(1e4)


def test_limit_penalties_count_only_the_excess():
    lower, upper = -torch.ones(29), torch.ones(29)
    inside = torch.zeros(1, 29)
    assert R.joint_position_limits(inside, lower, upper).item() == 0.0
    q = inside.clone()
    q[0, 0], q[0, 1] = 1.2, -1.5
    assert R.joint_position_limits(q, lower, upper).item() == pytest.approx(0.7, rel=1e-5)
    qd = torch.zeros(1, 29)
    qd[0, 2] = -25.0
    assert R.joint_velocity_limits(qd, torch.full((29,), 20.0)).item() == pytest.approx(5.0)
    assert R.action_limits(q, lower, upper).item() == pytest.approx(0.7, rel=1e-5)


def test_contact_air_time_penalises_short_flights_only():
    first = torch.tensor([[True, False]])
    assert R.contact_air_time(first, torch.tensor([[0.03, 0.0]]), 0.1).item() == pytest.approx(0.07, rel=1e-5)
    assert R.contact_air_time(first, torch.tensor([[0.4, 0.0]]), 0.1).item() == 0.0  # a real step
    assert R.contact_air_time(first, torch.tensor([[0.0, 0.0]]), 0.1).item() == 0.0  # no flight recorded (reset)
    assert R.contact_air_time(torch.tensor([[False, False]]), torch.tensor([[0.01, 0.01]]), 0.1).item() == 0.0
