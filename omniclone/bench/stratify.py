"""Automatic stratification: which OmniBench stratum a clip (or a 3 s window of a long clip) belongs to.

Levels use the paper's own statistics: a level's band runs halfway to the neighbouring level's mean
(e.g. walk medium 1.36 m/s spans 1.195-1.47 m/s, since slow is 1.03 and fast 1.58), and walk/run
split halfway between walk fast (1.58) and run slow (1.93). Category gates that the paper's table
cannot give come from the G1 and from physics, each stated where it is defined:
jumps need a flight phase, squats a pelvis lower than halfway between standing and the paper's
shallowest squat, locomotion a root speed of at least half the paper's slowest walk, and
(loco-)manipulation hands held out in front of the body or moving relative to it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from omniclone import rotations as rot
from omniclone.bench.motiongen.footgeom import sole_heights
from omniclone.bench.strata import CATEGORY_LEVELS, CLIP_FPS, CLIP_FRAMES, PAPER_STATISTICS, Category, Level, Stratum
from omniclone.embodiment.bodies import FOOT_INDICES, HAND_INDICES
from omniclone.embodiment.g1 import DEFAULT_ROOT_HEIGHT
from omniclone.motion.clip import MotionClip
from omniclone.motion.stats import longest_run


def _midpoint(a: Stratum, b: Stratum) -> float:
    return 0.5 * (PAPER_STATISTICS[a] + PAPER_STATISTICS[b])


def _s(category: Category, level: Level) -> Stratum:
    return Stratum(category, level)


C, L = Category, Level
# Level boundaries: (lower/upper split, upper split) on the category's statistic, ascending.
LEVEL_BOUNDARIES: dict[Category, tuple[float, float]] = {
    C.WALK: (_midpoint(_s(C.WALK, L.SLOW), _s(C.WALK, L.MEDIUM)), _midpoint(_s(C.WALK, L.MEDIUM), _s(C.WALK, L.FAST))),
    C.RUN: (_midpoint(_s(C.RUN, L.SLOW), _s(C.RUN, L.MEDIUM)), _midpoint(_s(C.RUN, L.MEDIUM), _s(C.RUN, L.FAST))),
    C.JUMP: (_midpoint(_s(C.JUMP, L.LOW), _s(C.JUMP, L.MEDIUM)), _midpoint(_s(C.JUMP, L.MEDIUM), _s(C.JUMP, L.HIGH))),
    C.SQUAT: (_midpoint(_s(C.SQUAT, L.LOW), _s(C.SQUAT, L.MEDIUM)), _midpoint(_s(C.SQUAT, L.MEDIUM), _s(C.SQUAT, L.HIGH))),
    C.MANIPULATION: (_midpoint(_s(C.MANIPULATION, L.LOW), _s(C.MANIPULATION, L.MEDIUM)), _midpoint(_s(C.MANIPULATION, L.MEDIUM), _s(C.MANIPULATION, L.HIGH))),
    C.LOCO_MANIPULATION: (
        _midpoint(_s(C.LOCO_MANIPULATION, L.LOW), _s(C.LOCO_MANIPULATION, L.MEDIUM)),
        _midpoint(_s(C.LOCO_MANIPULATION, L.MEDIUM), _s(C.LOCO_MANIPULATION, L.HIGH)),
    ),
}
# Walking becomes running halfway between the paper's fastest walk and slowest run.
WALK_RUN_SPEED = _midpoint(_s(C.WALK, L.FAST), _s(C.RUN, L.SLOW))
# Locomotion: at least half the paper's slowest walking level (slower windows count as standing).
LOCOMOTION_SPEED = 0.5 * PAPER_STATISTICS[_s(C.WALK, L.SLOW)]
# Squat: the pelvis drops below halfway between the G1 standing height and the paper's shallowest squat.
SQUAT_PELVIS = 0.5 * (DEFAULT_ROOT_HEIGHT + PAPER_STATISTICS[_s(C.SQUAT, L.HIGH)])
# Jump: both feet off the floor for longer than a running flight, and the pelvis rising by a jump's worth.
# Jump: both feet off the floor for longer than a running stride's flight (~0.1-0.18 s for the G1 at
# 2-3 m/s) and the pelvis rising; a 0.2 s flight is a hop of g t^2 / 8 = 5 cm. At running speed only a
# much longer flight (a running jump) counts.
JUMP_MIN_FLIGHT_S = 0.2
RUNNING_JUMP_MIN_FLIGHT_S = 0.35
JUMP_MIN_RISE = 0.04  # m of pelvis rise above the window's median
FLIGHT_CLEARANCE = 0.025  # m above the window's floor level for a foot to count as airborne
# The floor level of a window: a low percentile of the lowest sole point (feet rest on it most of the
# time even when running; real data dips a few cm into the floor at heel strikes, so not the minimum).
FLOOR_PERCENTILE = 25
# Running: flight phases between steps (walking always has a foot down) on at least 5 % of the frames,
# at no less than the paper's slowest walking speed (a jog); or simply faster than any walk.
RUN_MIN_FLIGHT_FRACTION = 0.05
JOG_MIN_SPEED = PAPER_STATISTICS[_s(C.WALK, L.SLOW)]
STEPPING_TRAVEL = 0.15  # m a foot may shift during standing work (more is stepping around)
# Manipulation: hands held out in front (carrying, reaching) or moving relative to the pelvis.
HANDS_FORWARD = 0.2  # m in front of the pelvis, heading frame (arms hanging or swinging: ~0.1 m)
HAND_ACTIVITY = 0.25  # m/s mean hand speed relative to the pelvis frame for standing work
# Walking swings the arms in anti-phase (left-right forward offset varies by 5-20 cm in LAFAN1 walks);
# carrying or holding keeps the hands together (< 3 cm).
ARM_SWING_MAX = 0.04
# On the floor (falls, get-ups, crawling): the pelvis tilted past this, or this low.
FLOOR_TILT = 1.0  # rad
FLOOR_PELVIS = 0.15  # m
WINDOW_S = (CLIP_FRAMES - 1) / CLIP_FPS


@dataclass(frozen=True)
class ClipFeatures:
    """What stratification reads from a clip."""

    root_speed_mean: float
    root_height_max: float
    root_height_min: float
    root_height_median: float
    hand_height_mean: float
    hands_forward: float  # m, mean forward offset of the hands from the pelvis in its heading frame
    hand_activity: float  # m/s, mean hand speed in the pelvis heading frame
    arm_swing: float  # m, std of the left-minus-right forward hand offset (walking swings the arms in anti-phase)
    longest_flight_s: float
    flight_fraction: float  # share of frames with both feet off the floor
    foot_travel: float  # m, the largest horizontal distance a foot covers over the window
    pelvis_rise: float  # m, max root height above the median
    max_tilt: float  # rad, largest pelvis tilt from upright

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Assignment:
    stratum: Stratum | None
    reason: str
    features: ClipFeatures


def clip_features(clip: MotionClip) -> ClipFeatures:
    speed = np.linalg.norm(clip.root_lin_vel[:, :2], axis=1)
    z = clip.root_pos[:, 2]
    hands = clip.body_pos[:, HAND_INDICES]
    heading = rot.quat_yaw_only(clip.root_quat)
    rel = rot.quat_apply_inverse(np.broadcast_to(heading[:, None], hands.shape[:2] + (4,)), hands - clip.root_pos[:, None])
    rel_vel = np.gradient(rel, clip.dt, axis=0) if clip.num_frames > 1 else np.zeros_like(rel)
    soles = sole_heights(clip.body_pos, clip.body_quat)
    floor = float(np.percentile(soles.min(axis=1), FLOOR_PERCENTILE))
    airborne = soles.min(axis=1) > floor + FLIGHT_CLEARANCE
    feet_xy = clip.body_pos[:, FOOT_INDICES, :2]
    up = rot.quat_apply(clip.root_quat, np.broadcast_to([0.0, 0.0, 1.0], (clip.num_frames, 3)))
    return ClipFeatures(
        root_speed_mean=float(speed.mean()),
        root_height_max=float(z.max()),
        root_height_min=float(z.min()),
        root_height_median=float(np.median(z)),
        hand_height_mean=float(hands[..., 2].mean()),
        hands_forward=float(rel[..., 0].mean()),
        hand_activity=float(np.linalg.norm(rel_vel, axis=-1).mean()),
        arm_swing=float(np.std(rel[:, 0, 0] - rel[:, 1, 0])),
        longest_flight_s=longest_run(airborne) / clip.fps,
        flight_fraction=float(airborne.mean()),
        foot_travel=float(np.linalg.norm(feet_xy - feet_xy[:1], axis=-1).max()),
        pelvis_rise=float(z.max() - np.median(z)),
        max_tilt=float(np.arccos(np.clip(up[:, 2], -1.0, 1.0)).max()),
    )



def level_of(category: Category, value: float) -> Level:
    """The level whose band holds `value` (bands from LEVEL_BOUNDARIES)."""
    lo, hi = LEVEL_BOUNDARIES[category]
    ascending = {
        C.WALK: (L.SLOW, L.MEDIUM, L.FAST),
        C.RUN: (L.SLOW, L.MEDIUM, L.FAST),
        C.JUMP: (L.LOW, L.MEDIUM, L.HIGH),
        C.SQUAT: (L.LOW, L.MEDIUM, L.HIGH),  # by the lowest pelvis: deeper is Low workspace
        C.MANIPULATION: (L.LOW, L.MEDIUM, L.HIGH),
        C.LOCO_MANIPULATION: (L.LOW, L.MEDIUM, L.HIGH),
    }[category]
    assert set(ascending) == set(CATEGORY_LEVELS[category])
    return ascending[0] if value < lo else ascending[1] if value < hi else ascending[2]


def stratify(clip: MotionClip) -> Assignment:
    """The stratum of a clip, or None with the reason it fits none (on the floor, standing idle)."""
    f = clip_features(clip)
    if f.max_tilt > FLOOR_TILT or f.root_height_min < FLOOR_PELVIS:
        return Assignment(None, "on the floor (fall, get-up)", f)
    moving = f.root_speed_mean >= LOCOMOTION_SPEED
    running_speed = f.root_speed_mean >= WALK_RUN_SPEED
    min_flight = RUNNING_JUMP_MIN_FLIGHT_S if running_speed else JUMP_MIN_FLIGHT_S
    if f.longest_flight_s >= min_flight and f.pelvis_rise >= JUMP_MIN_RISE:
        return Assignment(Stratum(C.JUMP, level_of(C.JUMP, f.root_height_max)), "long flight phase", f)
    engaged = f.hands_forward >= HANDS_FORWARD
    if f.root_height_min < SQUAT_PELVIS and not moving:
        return Assignment(Stratum(C.SQUAT, level_of(C.SQUAT, f.root_height_min)), "pelvis low", f)
    if moving:
        jogging = f.flight_fraction >= RUN_MIN_FLIGHT_FRACTION and f.root_speed_mean >= JOG_MIN_SPEED
        if running_speed or jogging:
            return Assignment(Stratum(C.RUN, level_of(C.RUN, f.root_speed_mean)), "running (speed or flight phases)", f)
        if engaged or f.arm_swing < ARM_SWING_MAX:
            return Assignment(Stratum(C.LOCO_MANIPULATION, level_of(C.LOCO_MANIPULATION, f.hand_height_mean)), "walking, hands out", f)
        return Assignment(Stratum(C.WALK, level_of(C.WALK, f.root_speed_mean)), "walking", f)
    if f.foot_travel > STEPPING_TRAVEL:
        return Assignment(None, "stepping slowly (neither standing nor walking)", f)
    if engaged or f.hand_activity >= HAND_ACTIVITY:
        return Assignment(Stratum(C.MANIPULATION, level_of(C.MANIPULATION, f.hand_height_mean)), "standing, hands working", f)
    return Assignment(None, "standing idle", f)


def windows(clip: MotionClip, window_s: float = WINDOW_S, hop_s: float | None = None) -> list[tuple[float, MotionClip]]:
    """Consecutive windows (start time, clip) of `window_s` seconds at the suite rate; a short clip is one window."""
    clip = clip.resample(CLIP_FPS)
    n = int(round(window_s * CLIP_FPS)) + 1
    hop = n - 1 if hop_s is None else max(1, int(round(hop_s * CLIP_FPS)))
    if clip.num_frames <= n:
        return [(0.0, clip)]
    return [(a / CLIP_FPS, clip[a : a + n]) for a in range(0, clip.num_frames - n + 1, hop)]
