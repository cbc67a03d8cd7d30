"""OmniBench's 18 strata (6 categories x 3 levels) and the statistics of the paper's suite, one definition each.

Each category is levelled by one statistic of the clip (DESIGN.md, "OmniBench definitions"):
walk and run by mean horizontal root speed, jump by the root's highest point, squat by its
lowest point, manipulation and loco-manipulation by the mean height of the hands.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from omniclone.embodiment.bodies import HAND_INDICES
from omniclone.motion.clip import MotionClip


class Category(str, Enum):
    LOCO_MANIPULATION = "loco_manipulation"
    MANIPULATION = "manipulation"
    SQUAT = "squat"
    WALK = "walk"
    RUN = "run"
    JUMP = "jump"

    @property
    def title(self) -> str:
        return _TITLES[self]


class Level(str, Enum):
    HIGH = "high"  # workspace categories and jump
    MEDIUM = "medium"
    LOW = "low"
    FAST = "fast"  # walk and run
    SLOW = "slow"

    @property
    def title(self) -> str:
        return self.value.capitalize()


_TITLES = {
    Category.LOCO_MANIPULATION: "Loco-manipulation",
    Category.MANIPULATION: "Manipulation",
    Category.SQUAT: "Squat",
    Category.WALK: "Walk",
    Category.RUN: "Run",
    Category.JUMP: "Jump",
}

# The paper's table order: levels as it lists them within each category.
CATEGORY_LEVELS: dict[Category, tuple[Level, Level, Level]] = {
    Category.LOCO_MANIPULATION: (Level.HIGH, Level.MEDIUM, Level.LOW),
    Category.MANIPULATION: (Level.HIGH, Level.MEDIUM, Level.LOW),
    Category.SQUAT: (Level.HIGH, Level.MEDIUM, Level.LOW),
    Category.WALK: (Level.FAST, Level.MEDIUM, Level.SLOW),
    Category.RUN: (Level.FAST, Level.MEDIUM, Level.SLOW),
    Category.JUMP: (Level.HIGH, Level.MEDIUM, Level.LOW),
}

CLIPS_PER_STRATUM = 20
CLIP_FPS = 30.0
CLIP_FRAMES = 90


class Statistic(str, Enum):
    """The per-clip number that levels a category."""

    ROOT_SPEED_MEAN = "root_speed_mean"  # m/s, horizontal
    ROOT_HEIGHT_MAX = "root_height_max"  # m
    ROOT_HEIGHT_MIN = "root_height_min"  # m
    HAND_HEIGHT_MEAN = "hand_height_mean"  # m, both wrist-yaw links

    @property
    def label(self) -> str:
        return _STAT_LABELS[self]


_STAT_LABELS = {
    Statistic.ROOT_SPEED_MEAN: "mean root speed (m/s)",
    Statistic.ROOT_HEIGHT_MAX: "root height max (m)",
    Statistic.ROOT_HEIGHT_MIN: "root height min (m)",
    Statistic.HAND_HEIGHT_MEAN: "hand height mean (m)",
}

CATEGORY_STATISTIC: dict[Category, Statistic] = {
    Category.LOCO_MANIPULATION: Statistic.HAND_HEIGHT_MEAN,
    Category.MANIPULATION: Statistic.HAND_HEIGHT_MEAN,
    Category.SQUAT: Statistic.ROOT_HEIGHT_MIN,
    Category.WALK: Statistic.ROOT_SPEED_MEAN,
    Category.RUN: Statistic.ROOT_SPEED_MEAN,
    Category.JUMP: Statistic.ROOT_HEIGHT_MAX,
}


@dataclass(frozen=True, order=True)
class Stratum:
    category: Category
    level: Level

    @property
    def key(self) -> str:
        """Folder and table key, e.g. 'walk/fast'."""
        return f"{self.category.value}/{self.level.value}"

    @property
    def title(self) -> str:
        return f"{self.category.title} {self.level.title}"

    @property
    def statistic(self) -> Statistic:
        return CATEGORY_STATISTIC[self.category]

    @property
    def paper_value(self) -> float:
        return PAPER_STATISTICS[self]

    @classmethod
    def parse(cls, key: str) -> "Stratum":
        try:
            category, level = key.split("/")
            stratum = cls(Category(category), Level(level))
        except ValueError as exc:
            raise ValueError(f"unknown stratum {key!r}; expected one of {[s.key for s in STRATA]}") from exc
        if stratum not in STRATA:
            raise ValueError(f"unknown stratum {key!r}; expected one of {[s.key for s in STRATA]}")
        return stratum


STRATA: tuple[Stratum, ...] = tuple(Stratum(c, lv) for c, levels in CATEGORY_LEVELS.items() for lv in levels)

# The paper's table of evaluation statistics (DESIGN.md): the mean over a stratum's clips of its statistic.
PAPER_STATISTICS: dict[Stratum, float] = {
    Stratum(Category.WALK, Level.SLOW): 1.03,
    Stratum(Category.WALK, Level.MEDIUM): 1.36,
    Stratum(Category.WALK, Level.FAST): 1.58,
    Stratum(Category.RUN, Level.SLOW): 1.93,
    Stratum(Category.RUN, Level.MEDIUM): 2.39,
    Stratum(Category.RUN, Level.FAST): 2.96,
    Stratum(Category.JUMP, Level.LOW): 1.21,
    Stratum(Category.JUMP, Level.MEDIUM): 1.48,
    Stratum(Category.JUMP, Level.HIGH): 1.64,
    Stratum(Category.SQUAT, Level.HIGH): 0.36,
    Stratum(Category.SQUAT, Level.MEDIUM): 0.34,
    Stratum(Category.SQUAT, Level.LOW): 0.26,
    Stratum(Category.LOCO_MANIPULATION, Level.HIGH): 0.93,
    Stratum(Category.LOCO_MANIPULATION, Level.MEDIUM): 0.80,
    Stratum(Category.LOCO_MANIPULATION, Level.LOW): 0.66,
    Stratum(Category.MANIPULATION, Level.HIGH): 0.99,
    Stratum(Category.MANIPULATION, Level.MEDIUM): 0.85,
    Stratum(Category.MANIPULATION, Level.LOW): 0.70,
}
STATISTIC_TOLERANCE = 0.10  # a built suite's stratum means must lie within 10 % of the paper's


def clip_statistic(clip: MotionClip, statistic: Statistic) -> float:
    """The levelling statistic of one clip."""
    if statistic is Statistic.ROOT_SPEED_MEAN:
        return float(np.linalg.norm(clip.root_lin_vel[:, :2], axis=1).mean())
    if statistic is Statistic.ROOT_HEIGHT_MAX:
        return float(clip.root_pos[:, 2].max())
    if statistic is Statistic.ROOT_HEIGHT_MIN:
        return float(clip.root_pos[:, 2].min())
    if statistic is Statistic.HAND_HEIGHT_MEAN:
        return float(clip.body_pos[:, HAND_INDICES, 2].mean())
    raise ValueError(f"unknown statistic {statistic!r}")


def clip_statistics(clip: MotionClip) -> dict[str, float]:
    """All four levelling statistics of a clip (what the manifest stores per clip)."""
    return {s.value: clip_statistic(clip, s) for s in Statistic}
