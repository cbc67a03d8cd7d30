"""MuJoCo's per-frame FK (`FrameKinematics`) and the batched numpy FK give the same link poses, and
`complete_bodies` gives the same observation whichever of the two it uses."""

import threading

import numpy as np

from omniclone import rotations as rot
from omniclone.controller import observations as O
from omniclone.embodiment import DEFAULT_JOINT_POS, joint_limits
from omniclone.embodiment.frame_kinematics import FrameKinematics, thread_frame_kinematics
from omniclone.embodiment.kinematics import g1_kinematics
from omniclone.motion.frame import ReferenceFrame


def _random_configs(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    limits = joint_limits()
    lo, hi = limits.lower, limits.upper
    joints = rng.uniform(lo, hi, size=(n, len(DEFAULT_JOINT_POS)))
    root_pos = rng.normal(0, 1, size=(n, 3))
    root_quat = rot.quat_normalize(rng.normal(size=(n, 4)))
    return root_pos, root_quat, joints


def test_per_frame_fk_equals_batched_fk():
    root_pos, root_quat, joints = _random_configs(50)
    pos_b, quat_b = g1_kinematics().fk(root_pos, root_quat, joints)
    kin = FrameKinematics()
    for i in range(len(joints)):
        pos, quat = kin.body_poses(root_pos[i], root_quat[i], joints[i])
        np.testing.assert_allclose(pos, pos_b[i], atol=1e-9)
        np.testing.assert_allclose(rot.quat_to_matrix(quat), rot.quat_to_matrix(quat_b[i]), atol=1e-9)


def test_each_thread_gets_its_own_kinematics():
    seen = []
    worker = threading.Thread(target=lambda: seen.append(thread_frame_kinematics()))
    worker.start()
    worker.join()
    assert thread_frame_kinematics() is thread_frame_kinematics() and seen[0] is not thread_frame_kinematics()


def _frames(n: int) -> list[ReferenceFrame]:
    root_pos, root_quat, joints = _random_configs(n, seed=1)
    z = np.zeros(3)
    return [ReferenceFrame(0.02 * i, root_pos[i], root_quat[i], joints[i], np.zeros(29), z, z) for i in range(n)]


def test_small_and_large_windows_give_the_same_link_poses():
    frames = _frames(O.SMALL_FK_BATCH + 4)
    large = O.complete_bodies(frames)  # over the threshold: batched numpy FK
    small = [O.complete_bodies([f])[0] for f in frames]  # one at a time: MuJoCo
    for a, b in zip(large, small):
        np.testing.assert_allclose(a.body_pos, b.body_pos, atol=1e-9)
        np.testing.assert_allclose(rot.quat_to_matrix(a.body_quat), rot.quat_to_matrix(b.body_quat), atol=1e-9)


def test_a_repeated_frame_is_solved_once_and_shared():
    f = _frames(1)[0]
    out = O.complete_bodies([f] * 9)
    assert all(o is out[0] for o in out) and out[0] is not f and f.body_pos is None
    assert out[0].body_pos.shape == (30, 3) and out[0].body_quat.shape == (30, 4)


def test_body_parents_are_the_kinematic_tree_pinocchio_reads():
    from omniclone.embodiment.bodies import BODY_INDEX

    parents = FrameKinematics().body_parents()
    tree = [link.parent for link in g1_kinematics()._links]  # read from the Pinocchio model of the same MJCF
    np.testing.assert_array_equal(parents, tree)
    assert parents[BODY_INDEX["pelvis"]] == -1 and parents[BODY_INDEX["left_knee_link"]] == BODY_INDEX["left_hip_yaw_link"]
