"""Fast, varied mocap on the LAFAN1 rig: no phantom squats, no root jumps, joints seldom at their speed bound.

The synthetic clips (`synthetic_lafan1`) run everywhere; real LAFAN1 BVH files (Ubisoft La Forge, CC BY-NC-ND,
never committed) are read from the folder named by OMNICLONE_LAFAN1_BVH when it is set. Bounds per clip
(issue: retargeting on fast, varied mocap): the robot pelvis never more than 0.15 m below the scaled human's
while both human feet are down; root steps faster than 2 m/s (30 Hz) no more than the human hips' plus 2;
a joint at its speed bound in < 5 % of the frames; no sole more than 1 cm below the floor, stance feet not sliding.
"""

import os
import warnings
from pathlib import Path

import numpy as np
import pytest

from omniclone.retarget import follow_quality, load_human_motion, motion_quality, retarget

from .synthetic_lafan1 import CASES, STANDING_HIPS, synthetic_motion

LAFAN1_ENV = "OMNICLONE_LAFAN1_BVH"


def _check(result, *, slide: float = 0.05) -> None:
    q, f = motion_quality(result.clip), follow_quality(result)
    assert f.pelvis_sunk_frames == 0 and f.pelvis_sunk < 0.15, f
    assert f.root_outliers <= f.human_hip_outliers + 2, f
    assert f.bound_active_fraction < 0.05, f
    assert q.lowest_foot_point > -0.01 and q.joints_outside_limits == 0, q
    assert q.stance_foot_speed < slide, q


@pytest.fixture(scope="module")
def synthetic_results():
    return {name: retarget(synthetic_motion(name), fps=50) for name in CASES}


def test_synthetic_clips_load_as_lafan1_in_metres_z_up():
    human = synthetic_motion("arm_raises")
    assert human.skeleton.name == "lafan1" and human.meta["units"] == "cm" and human.fps == 30.0
    hips = human.keypoints()[0, :2].mean(axis=0)
    assert abs(hips[2] - (STANDING_HIPS - 2.0) / 100) < 0.01  # mid-hip (the hip joints) of the standing actor, z up
    assert abs(human.keypoints()[:, 4:6, 2].min() - 0.08) < 1e-6  # ankles never below their standing height


@pytest.mark.parametrize("name", list(CASES))
def test_fast_synthetic_motion_keeps_pelvis_root_and_joints_with_the_human(synthetic_results, name):
    result = synthetic_results[name]
    _check(result)
    f = follow_quality(result)
    # the pelvis follows the scaled human's height closely on average, not only within the 0.15 m bound
    assert f.pelvis_height_error < 0.02 and f.pelvis_sunk < 0.05, f


def test_fast_overhead_arm_raises_leave_the_pelvis_still(synthetic_results):
    """The arms go overhead and back at ~12 rad/s while the human stands still. Before the limb targets were kept
    off the root, the IK lowered and shifted the pelvis to chase the hands (the phantom squats)."""
    clip = synthetic_results["arm_raises"].clip
    assert np.ptp(clip.root_pos, axis=0).max() < 0.02
    assert np.linalg.norm(np.diff(clip.root_pos, axis=0), axis=1).max() * clip.fps < 0.3


def test_crouch_goes_as_deep_as_the_scaled_human(synthetic_results):
    result = synthetic_results["crouch_and_rise"]
    target, pelvis = result.targets["pelvis"][:, 2], result.clip.root_pos[:, 2]
    assert target.min() < 0.45  # a real squat of the human ...
    assert abs(pelvis.min() - target.min()) < 0.03  # ... which the robot follows down and back up
    assert abs(pelvis[-1] - target[-1]) < 0.02


def _lafan1_files() -> list[Path]:
    folder = os.environ.get(LAFAN1_ENV)
    if not folder:
        return []
    return sorted(Path(folder).glob("*.bvh"))


@pytest.mark.slow
@pytest.mark.skipif(not _lafan1_files(), reason=f"no LAFAN1 BVH files: set {LAFAN1_ENV} to a folder of them (not redistributable)")
@pytest.mark.parametrize("path", _lafan1_files(), ids=lambda p: p.stem)
def test_real_lafan1_clips(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        human = load_human_motion(path)
    assert human.skeleton.name == "lafan1"
    _check(retarget(human, fps=50), slide=0.12)  # the clips: 0.069 / 0.110 m/s before, to be no worse
