"""The 18 strata, the paper's statistics and the level bands derived from them."""

import numpy as np
import pytest

from omniclone.bench.strata import PAPER_STATISTICS, STRATA, Category, Level, Stratum, clip_statistic, Statistic
from omniclone.bench.stratify import LEVEL_BOUNDARIES, LOCOMOTION_SPEED, SQUAT_PELVIS, WALK_RUN_SPEED, level_of
from tests.helpers import swaying_clip


def test_eighteen_strata_with_the_papers_statistics():
    assert len(STRATA) == 18 and len(set(STRATA)) == 18
    assert {s.category for s in STRATA} == set(Category)
    assert PAPER_STATISTICS[Stratum(Category.RUN, Level.FAST)] == 2.96
    assert PAPER_STATISTICS[Stratum(Category.SQUAT, Level.LOW)] == 0.26
    assert PAPER_STATISTICS[Stratum(Category.MANIPULATION, Level.HIGH)] == 0.99
    assert Stratum.parse("jump/high") == Stratum(Category.JUMP, Level.HIGH)
    with pytest.raises(ValueError, match="unknown stratum 'walk/high'"):
        Stratum.parse("walk/high")


def test_level_bands_run_halfway_to_the_neighbouring_levels():
    assert LEVEL_BOUNDARIES[Category.WALK] == pytest.approx(((1.03 + 1.36) / 2, (1.36 + 1.58) / 2))
    assert WALK_RUN_SPEED == pytest.approx((1.58 + 1.93) / 2)
    assert LOCOMOTION_SPEED == pytest.approx(1.03 / 2)
    assert SQUAT_PELVIS == pytest.approx((0.76 + 0.36) / 2)
    # every paper mean sits inside its own band
    for s in STRATA:
        assert level_of(s.category, s.paper_value) == s.level, s.key


def test_clip_statistics_read_the_right_quantity():
    clip = swaying_clip(seconds=2.0, speed=0.8, yaw_rate=0.0)
    assert clip_statistic(clip, Statistic.ROOT_SPEED_MEAN) == pytest.approx(np.linalg.norm(clip.root_lin_vel[:, :2], axis=1).mean())
    assert clip_statistic(clip, Statistic.ROOT_HEIGHT_MAX) == pytest.approx(clip.root_pos[:, 2].max())
    assert clip_statistic(clip, Statistic.ROOT_HEIGHT_MIN) == pytest.approx(clip.root_pos[:, 2].min())
    assert 0.5 < clip_statistic(clip, Statistic.HAND_HEIGHT_MEAN) < 1.0
