"""The procedural generator: valid G1 motions whose statistics hit their targets and stratify back into their stratum."""

import numpy as np
import pytest

from omniclone.bench.builder import generate_clip
from omniclone.bench.motiongen.footgeom import sole_heights
from omniclone.bench.motiongen.gait import GRAVITY
from omniclone.bench.motiongen.recipes import target_values
from omniclone.bench.motiongen.validity import check_validity
from omniclone.bench.strata import CLIP_FPS, CLIP_FRAMES, Stratum, clip_statistic
from omniclone.bench.stratify import stratify
from omniclone.embodiment import joint_limits
from omniclone.motion import MotionClip

ONE_PER_CATEGORY = ["walk/fast", "run/fast", "jump/high", "squat/low", "manipulation/low", "loco_manipulation/high"]


@pytest.fixture(scope="module")
def generated():
    out = {}
    for key in ONE_PER_CATEGORY:
        s = Stratum.parse(key)
        target = float(target_values(s, 0)[0])
        out[key] = (target, generate_clip(0, s, 0, target))
    return out


@pytest.mark.parametrize("key", ONE_PER_CATEGORY)
def test_clip_is_valid_hits_its_target_and_stratifies_back(generated, key):
    target, g = generated[key]
    clip = g.clip
    s = Stratum.parse(key)
    assert clip.num_frames == CLIP_FRAMES and clip.fps == CLIP_FPS
    report = check_validity(clip)
    assert report.ok, report.problems()
    lim = joint_limits()
    assert np.all(clip.joint_pos >= lim.lower) and np.all(clip.joint_pos <= lim.upper)
    assert sole_heights(clip.body_pos, clip.body_quat).min() > -0.003
    # clips hit their drawn target to ~1 cm (hand heights come out of a whole-body IK with limits); strata are 13 cm apart
    assert clip_statistic(clip, s.statistic) == pytest.approx(target, abs=0.02)
    assert stratify(clip).stratum == s
    assert g.entry.statistics[s.statistic.value] == pytest.approx(clip_statistic(clip, s.statistic))


def _airborne(clip: MotionClip) -> np.ndarray:
    return sole_heights(clip.body_pos, clip.body_quat).min(axis=1) > 0.01


def test_running_has_flight_phases_and_walking_none(generated):
    run = generated["run/fast"][1].clip
    walk = generated["walk/fast"][1].clip
    assert _airborne(run).mean() > 0.15
    assert not _airborne(walk).any()


def test_jump_flight_is_ballistic(generated):
    clip = generated["jump/high"][1].clip
    meta = generated["jump/high"][1].entry.params
    z = clip.root_pos[:, 2]
    idx = np.flatnonzero(_airborne(clip))
    inner = idx[2:-2]  # frames well inside the flight
    acc = (z[inner + 1] - 2 * z[inner] + z[inner - 1]) * clip.fps**2
    assert len(inner) > 10
    np.testing.assert_allclose(acc, -GRAVITY, atol=0.05)
    assert z.max() == pytest.approx(meta["apex"], abs=0.005)


def test_validity_catches_a_foot_through_the_floor_and_a_joint_past_its_limit(generated):
    clip = generated["squat/low"][1].clip
    sunk = MotionClip(clip.fps, clip.root_pos - [0.0, 0.0, 0.02], clip.root_quat, clip.joint_pos)
    assert any("below the floor" in p for p in check_validity(sunk).problems())
    bent = clip.joint_pos.copy()
    bent[:, 3] = joint_limits().upper[3] + 0.1
    assert any("outside limits" in p for p in check_validity(MotionClip(clip.fps, clip.root_pos, clip.root_quat, bent)).problems())
    sliding = clip.root_pos + np.outer(np.arange(clip.num_frames) * 0.01, [1.0, 0.0, 0.0])
    assert any("slides" in p for p in check_validity(MotionClip(clip.fps, sliding, clip.root_quat, clip.joint_pos)).problems())
