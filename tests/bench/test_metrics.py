"""MPJPE (global and root-relative), velocity error, the failure and fall rules, aggregation over successes."""

import numpy as np
import pytest

from omniclone import rotations as rot
from omniclone.bench.metrics import EpisodeScorer, aggregate, frame_errors
from omniclone.embodiment import ANCHOR_INDEX, DEFAULT_JOINT_POS
from omniclone.embodiment.kinematics import g1_kinematics


def _pose(root_pos, yaw=0.0):
    q = rot.yaw_to_quat(np.array(yaw))
    pos, _ = g1_kinematics().fk(np.asarray(root_pos, dtype=float), q, DEFAULT_JOINT_POS)
    return pos, q


def test_translation_counts_globally_but_not_root_relative():
    ref_pos, ref_q = _pose([0.0, 0.0, 0.76])
    robot_pos, robot_q = _pose([0.1, 0.0, 0.76])
    vel = np.zeros((30, 3))
    e = frame_errors(robot_pos, vel, robot_pos[0], robot_q, ref_pos, vel, ref_pos[0], ref_q)
    assert e.global_error == pytest.approx(0.1)
    assert e.root_relative_error == pytest.approx(0.0, abs=1e-12)
    assert e.velocity_error == 0.0


def test_heading_offset_is_removed_root_relative():
    ref_pos, ref_q = _pose([1.0, 2.0, 0.76], yaw=0.0)
    robot_pos, robot_q = _pose([0.0, 0.0, 0.76], yaw=0.7)
    vel = np.zeros((30, 3))
    e = frame_errors(robot_pos, vel, robot_pos[0], robot_q, ref_pos, vel, ref_pos[0], ref_q)
    assert e.global_error > 1.0
    assert e.root_relative_error == pytest.approx(0.0, abs=1e-9)


def test_posture_error_is_seen_by_both_and_velocity_error_is_a_mean_over_tracked_bodies():
    ref_pos, ref_q = _pose([0.0, 0.0, 0.76])
    robot_pos = ref_pos.copy()
    robot_pos[ANCHOR_INDEX] += [0.0, 0.0, 0.14]  # one of 14 tracked bodies off by 0.14 m
    v_ref = np.zeros((30, 3))
    v_rob = np.tile([0.5, 0.0, 0.0], (30, 1))
    e = frame_errors(robot_pos, v_rob, ref_pos[0], ref_q, ref_pos, v_ref, ref_pos[0], ref_q)
    assert e.global_error == pytest.approx(0.01)
    assert e.root_relative_error == pytest.approx(0.01)
    assert e.velocity_error == pytest.approx(0.5)
    assert e.anchor_height_error == pytest.approx(0.14)


def _errors(g, anchor=0.0):
    from omniclone.bench.metrics import FrameErrors

    return FrameErrors(g, g / 2, 0.1, anchor)


def test_failure_rules_and_aggregation_over_successes():
    ok = EpisodeScorer()
    for k in range(1, 10):
        assert ok.add(k, _errors(0.05))
    lost = EpisodeScorer()
    assert lost.add(1, _errors(0.2))
    assert not lost.add(2, _errors(0.51))  # mean tracked-body error beyond 0.5 m
    fell = EpisodeScorer()
    assert not fell.add(1, _errors(0.1, anchor=0.26))  # anchor height error beyond 0.25 m
    results = [ok.result("p", "a", "walk/slow", 10), lost.result("p", "b", "walk/slow", 10), fell.result("p", "c", "walk/slow", 10)]
    assert results[0].success and results[0].mpjpe_global_mm == pytest.approx(50.0)
    assert not results[1].success and not results[1].fell and results[1].failure_frame == 2
    assert results[2].fell and results[2].failure_frame == 1
    score = aggregate(results)
    assert score.sr == pytest.approx(1 / 3)
    assert score.falls == 1
    assert score.mpjpe_global_mm == pytest.approx(50.0)  # successful episodes only
    assert score.mpjpe_root_mm == pytest.approx(25.0)
