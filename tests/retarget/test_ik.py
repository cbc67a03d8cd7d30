"""G1 differential IK: the box-constrained QP is exact, targets are reached, limits are never crossed."""

import numpy as np
import pytest
from scipy.optimize import minimize

from omniclone.embodiment import BODY_NAMES, DEFAULT_JOINT_POS, TRACKED_BODIES, VELOCITY_LIMIT, joint_limits
from omniclone.embodiment.kinematics import g1_kinematics
from omniclone.retarget.ik import FrameTask, G1IK, IKState, solve_box_qp


def test_box_qp_matches_a_general_solver(rng):
    for _ in range(20):
        n = 12
        M = rng.normal(size=(n, n))
        H = M @ M.T + 0.1 * np.eye(n)
        g = rng.normal(size=n) * 3
        lo = -rng.uniform(0.0, 1.0, n)
        hi = rng.uniform(0.0, 1.0, n)
        x = solve_box_qp(H, g, lo, hi)
        ref = minimize(lambda z: 0.5 * z @ H @ z + g @ z, np.zeros(n), jac=lambda z: H @ z + g, bounds=list(zip(lo, hi)), method="L-BFGS-B", options={"ftol": 1e-15, "gtol": 1e-12})
        assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12)
        f = lambda z: 0.5 * z @ H @ z + g @ z  # noqa: E731
        assert f(x) <= f(ref.x) + 1e-8


def _targets_from(rng, noise=0.3):
    lim = joint_limits()
    q = np.clip(DEFAULT_JOINT_POS + rng.normal(scale=noise, size=29), lim.lower + 0.05, lim.upper - 0.05)
    root_pos, root_quat = np.array([0.1, -0.05, 0.74]), np.array([0.995, 0.02, 0.03, 0.09])
    root_quat /= np.linalg.norm(root_quat)
    pos, quat = g1_kinematics().fk(root_pos, root_quat, q)
    tasks = [FrameTask(b, pos[BODY_NAMES.index(b)], quat[BODY_NAMES.index(b)], 1.0, 0.3) for b in TRACKED_BODIES]
    return tasks, pos


def test_reaches_reachable_targets_within_limits(rng):
    ik = G1IK()
    lim = joint_limits()
    for _ in range(3):
        tasks, pos = _targets_from(rng)
        state = ik.solve(tasks, IKState(), iterations=30)
        reached, _ = g1_kinematics().fk(state.root_pos, state.root_quat, state.joint_pos)
        idx = [BODY_NAMES.index(t.frame) for t in tasks]
        assert np.abs(reached[idx] - pos[idx]).max() < 1e-3
        assert np.all(state.joint_pos >= lim.lower - 1e-9) and np.all(state.joint_pos <= lim.upper + 1e-9)


def test_unreachable_target_stops_at_the_joint_limit():
    ik = G1IK()
    lim = joint_limits()
    start = IKState()
    hand, _ = ik.frame_poses(start, ["left_wrist_yaw_link"])
    far = hand[0] + np.array([0.0, 2.0, 0.0])  # two metres to the left: arm at its limits
    state = ik.solve([FrameTask("left_wrist_yaw_link", far, None, 1.0, 0.0)], start, iterations=40, fix_root=True)
    assert np.all(state.joint_pos >= lim.lower - 1e-9) and np.all(state.joint_pos <= lim.upper + 1e-9)
    np.testing.assert_allclose(state.root_pos, start.root_pos)
    new_hand, _ = ik.frame_poses(state, ["left_wrist_yaw_link"])
    assert new_hand[0, 1] > hand[0, 1] + 0.1  # moved towards the target as far as the arm allows


def test_velocity_limits_bound_each_step(rng):
    ik = G1IK()
    tasks, _ = _targets_from(rng, noise=0.6)
    dt = 0.02
    start = IKState()
    state = ik.solve(tasks, start, dt=dt, iterations=5)
    step = np.abs(state.joint_pos - start.joint_pos)
    assert np.all(step <= VELOCITY_LIMIT * dt + 1e-9)
    assert step.max() > 0.1 * (VELOCITY_LIMIT * dt).min()


def test_unknown_frame_is_a_clear_error():
    with pytest.raises(KeyError, match="no frame 'left_hand'"):
        G1IK().solve([FrameTask("left_hand", np.zeros(3))], IKState())


def test_a_task_restricted_to_joints_cannot_move_the_root_or_other_joints():
    """A wrist target 0.5 m above the shoulder, out of the arm's reach: restricted to the left arm's joints it moves
    them only; unrestricted, the IK also moves the root and the other joints towards it."""
    from omniclone.embodiment.g1 import JOINT_NAMES

    ik = G1IK()
    arm = tuple(i for i, n in enumerate(JOINT_NAMES) if n.startswith("left_") and ("shoulder" in n or "elbow" in n or "wrist" in n))
    init = IKState()
    pos, _ = g1_kinematics().fk(init.root_pos, init.root_quat, init.joint_pos)
    goal = pos[BODY_NAMES.index("left_shoulder_roll_link")] + np.array([0.0, 0.0, 0.9])
    held = FrameTask("pelvis", init.root_pos, init.root_quat, 0.1, 0.1)
    free = ik.solve([held, FrameTask("left_wrist_yaw_link", goal, None, 5.0, 0.0)], init, iterations=10)
    kept = ik.solve([held, FrameTask("left_wrist_yaw_link", goal, None, 5.0, 0.0, joints=arm)], init, iterations=10)
    others = np.setdiff1d(np.arange(29), arm)
    np.testing.assert_allclose(kept.root_pos, init.root_pos, atol=1e-9)
    np.testing.assert_allclose(kept.joint_pos[others], init.joint_pos[others], atol=1e-9)
    assert np.abs(kept.joint_pos[list(arm)] - init.joint_pos[list(arm)]).max() > 0.5
    assert np.linalg.norm(free.root_pos - init.root_pos) > 0.005 and np.abs(free.joint_pos[others] - init.joint_pos[others]).max() > 0.05


def test_guess_and_root_step_stay_within_the_bounds_counted_from_init():
    ik = G1IK()
    init = IKState()
    pos, quat = g1_kinematics().fk(init.root_pos, init.root_quat, init.joint_pos)
    tasks = [FrameTask("pelvis", init.root_pos + np.array([0.3, 0.0, 0.0]), init.root_quat, 1.0, 1.0)]
    tasks += [FrameTask(f, pos[BODY_NAMES.index(f)], quat[BODY_NAMES.index(f)], 1.0, 1.0) for f in ("left_wrist_yaw_link", "right_wrist_yaw_link")]
    dt = 0.02
    guess = IKState(init.root_pos + np.array([0.5, 0.0, 0.0]), init.root_quat, init.joint_pos + 1.0)
    out = ik.solve(tasks, init, dt=dt, iterations=4, guess=guess, root_step=(np.zeros(3), 0.01))
    assert np.all(np.abs(out.joint_pos - init.joint_pos) <= VELOCITY_LIMIT * dt * (1 + 1e-9))
    # the pelvis target 0.3 m away, the root about 1 cm per frame (the bound is on the free flyer's velocity, in its
    # rotating frame: the world step differs by what the 4 iterations turn it)
    assert np.abs(out.root_pos - init.root_pos).max() < 0.015
