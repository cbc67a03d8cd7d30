"""Per-stratum recipes: draw a clip's motion parameters from a seed so its statistic hits a target value.

Each stratum's 20 target values are spread evenly (then shuffled) about the paper's mean, so the
stratum mean equals the paper's and every clip stays inside its level's band (see stratify.py).
The rest of each motion (cadence, turns, arm swing, stance, jump distance, hand pattern ...) is
drawn from the clip's own random generator: a clip is a pure function of (suite seed, stratum, index).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from omniclone.bench.motiongen.gait import GaitParams, gait_targets
from omniclone.bench.motiongen.hands import HandWaypoint
from omniclone.bench.motiongen.jump import JumpParams, jump_targets
from omniclone.bench.motiongen.locomanip import LocoManipulationParams, locomanipulation_targets
from omniclone.bench.motiongen.manipulation import STAND_HEIGHT, ManipulationParams, manipulation_targets
from omniclone.bench.motiongen.squat import SquatParams, squat_targets
from omniclone.bench.motiongen.targets import MotionTargets
from omniclone.bench.strata import CLIP_FPS, CLIP_FRAMES, CLIPS_PER_STRATUM, Category, Stratum

DURATION = (CLIP_FRAMES - 1) / CLIP_FPS

# Half-width of each stratum's spread of per-clip target values about the paper's mean, chosen to stay
# inside the level's band (stratify.LEVEL_BOUNDARIES) with a margin.
TARGET_SPREAD: dict[str, float] = {
    "walk/slow": 0.12, "walk/medium": 0.08, "walk/fast": 0.08,
    "run/slow": 0.14, "run/medium": 0.18, "run/fast": 0.22,
    "jump/low": 0.09, "jump/medium": 0.05, "jump/high": 0.05,
    "squat/high": 0.007, "squat/medium": 0.007, "squat/low": 0.02,
    "manipulation/high": 0.05, "manipulation/medium": 0.05, "manipulation/low": 0.05,
    "loco_manipulation/high": 0.045, "loco_manipulation/medium": 0.045, "loco_manipulation/low": 0.045,
}


# Where the G1 cannot follow the paper's mean exactly, the targets centre a little off it (still well
# within the 10 % tolerance): its hips and ankles bottom out near a 0.25 m pelvis, so the deepest squats
# centre at 0.27 m rather than 0.26 m.
TARGET_CENTRE_OFFSET: dict[str, float] = {"squat/low": 0.01}


def target_values(stratum: Stratum, seed: int) -> np.ndarray:
    """The 20 per-clip statistic targets of a stratum: evenly spread about the paper's mean, shuffled."""
    n = CLIPS_PER_STRATUM
    offsets = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    rng = np.random.default_rng([seed, _stratum_id(stratum), 7])
    centre = stratum.paper_value + TARGET_CENTRE_OFFSET.get(stratum.key, 0.0)
    return centre + TARGET_SPREAD[stratum.key] * rng.permutation(offsets)


def _stratum_id(stratum: Stratum) -> int:
    from omniclone.bench.strata import STRATA

    return STRATA.index(stratum)


def clip_rng(seed: int, stratum: Stratum, index: int, attempt: int) -> np.random.Generator:
    return np.random.default_rng([seed, _stratum_id(stratum), index, attempt])


@dataclass
class Recipe:
    """A drawn clip: its targets and the parameters that made them (stored in the manifest)."""

    targets: MotionTargets
    params: dict
    calibrate_hands: bool = False  # shift hand heights until the realised mean hits the target


def draw(stratum: Stratum, target: float, rng: np.random.Generator, name: str) -> Recipe:
    maker = {
        Category.WALK: _walk,
        Category.RUN: _run,
        Category.JUMP: _jump,
        Category.SQUAT: _squat,
        Category.MANIPULATION: _manipulation,
        Category.LOCO_MANIPULATION: _loco_manipulation,
    }[stratum.category]
    return maker(target, rng, name)


def _u(rng, lo, hi) -> float:
    return float(rng.uniform(lo, hi))


# Gait parameters drawn per clip, in draw order: (low, high) uniform, plus `slope` x speed where given;
# ("sometimes", p, low, high) draws with probability p, else 0.
WALK_DRAWS: dict[str, tuple] = {
    "cadence": (2.15, 2.4, 0.75),  # steps/s; the G1's short legs need a brisk cadence for long strides
    "duty": (0.53, 0.58),
    "step_width": (0.22, 0.27),
    "pelvis_height": (0.72, 0.75),
    "bounce": (0.008, 0.018),
    "sway": (0.01, 0.03),
    "clearance": (0.05, 0.08),
    "turn_rate": ("sometimes", 0.6, -0.35, 0.35),
    "lean": (0.02, 0.1, 0.03),
    "pelvis_yaw": (0.02, 0.08),
    "arm_swing": (0.15, 0.45),
    "elbow": (0.3, 0.8),
    "heel_off": (0.3, 0.5),
    "phase": (0.0, 1.0),
}
RUN_DRAWS: dict[str, tuple] = {
    "cadence": (2.95, 3.15, 0.35),
    "duty": (0.26, 0.32),  # each foot down for < half a stride: flight phases
    "step_width": (0.2, 0.25),
    "pelvis_height": (0.72, 0.75),
    "sway": (0.005, 0.015),
    "clearance": (0.12, 0.16, 0.03),
    "turn_rate": ("sometimes", 0.5, -0.3, 0.3),
    "lean": (0.08, 0.16, 0.03),
    "pelvis_pitch": (0.04, 0.1),
    "pelvis_yaw": (0.03, 0.09),
    "arm_swing": (0.4, 0.8),
    "elbow": (1.0, 1.5),
    "heel_off": (0.4, 0.6),
    "phase": (0.0, 1.0),
}


def _draw_gait(rng, speed: float, draws: dict[str, tuple], **fixed) -> GaitParams:
    values = {}
    for key, spec in draws.items():
        if spec[0] == "sometimes":
            _, p, lo, hi = spec
            values[key] = _u(rng, lo, hi) if rng.random() < p else 0.0
        else:
            lo, hi, *slope = spec
            values[key] = _u(rng, lo, hi) + (slope[0] * speed if slope else 0.0)
    return GaitParams(speed=speed, **values, **fixed)


def _walk(speed: float, rng, name: str) -> Recipe:
    p = _draw_gait(rng, speed, WALK_DRAWS)
    return Recipe(gait_targets(p, DURATION, CLIP_FPS, name), _asdict(p))


def _run(speed: float, rng, name: str) -> Recipe:
    p = _draw_gait(rng, speed, RUN_DRAWS, lift_lead=0.0)
    return Recipe(gait_targets(p, DURATION, CLIP_FPS, name), _asdict(p))


def _jump(apex: float, rng, name: str) -> Recipe:
    p = JumpParams(
        apex=apex,
        stand_height=_u(rng, 0.72, 0.75),
        crouch_height=_u(rng, 0.52, 0.6),
        landing_height=_u(rng, 0.52, 0.6),
        distance=_u(rng, 0.0, 0.45) if rng.random() < 0.6 else 0.0,
        turn=_u(rng, -1.0, 1.0) if rng.random() < 0.4 else 0.0,
        width=_u(rng, 0.22, 0.28),
        lead_in=_u(rng, 0.1, 0.35),
        crouch_time=_u(rng, 0.3, 0.45),
        tuck=_u(rng, 0.1, 0.3),
        arm_back=_u(rng, 0.5, 1.0),
        arm_up=_u(rng, 1.0, 2.0),
        yaw=_u(rng, -np.pi, np.pi),
    )
    return Recipe(jump_targets(p, DURATION, CLIP_FPS, name), _asdict(p))


def _squat(depth: float, rng, name: str) -> Recipe:
    reps = 2 if rng.random() < 0.25 and depth > 0.3 else 1  # the deepest squats are too slow for two in 3 s
    move = DURATION - 0.4 if reps == 1 else (DURATION - 0.3) / 2
    descent = _u(rng, 0.4, 0.5) * move
    hold = _u(rng, 0.05, 0.15) * move
    p = SquatParams(
        depth=depth,
        stand_height=_u(rng, 0.72, 0.75),
        width=_u(rng, 0.26, 0.36),
        toe_out=_u(rng, 0.05, 0.3),
        lead_in=_u(rng, 0.1, 0.3),
        descent=descent,
        hold=hold,
        ascent=move - descent - hold,
        reps=reps,
        pelvis_pitch=_u(rng, 0.35, 0.6),
        torso_pitch=_u(rng, 0.2, 0.45),
        arm_raise=_u(rng, 0.6, 1.5),
        yaw=_u(rng, -np.pi, np.pi),
    )
    return Recipe(squat_targets(p, DURATION, CLIP_FPS, name), _asdict(p))


ARM_REACH = 0.36  # m from the shoulder pitch joint to the wrist, with a margin (the G1 arm reaches ~0.38)
SHOULDER_ABOVE_PELVIS = 0.29  # m, standing upright
LEAN_SHOULDER_FORWARD = 0.08  # m the shoulders move forward when the torso leans towards a low target


def reachable_forward(height: float, pelvis: float) -> float:
    """How far in front of the pelvis a wrist can be at `height` (m), from the arm's reach."""
    drop = pelvis + SHOULDER_ABOVE_PELVIS - height
    return LEAN_SHOULDER_FORWARD + float(np.sqrt(max(ARM_REACH**2 - drop**2, 0.0)))


def _hand_sequence(level: float, rng, *, n_moves: int, reach: tuple[float, float], bimanual: bool, spread: float, pelvis: float) -> tuple[HandWaypoint, ...]:
    """Waypoints at heights about `level`: bimanual (an object between the hands) or one active hand."""
    times = np.linspace(0.0, DURATION, n_moves + 1)
    heights = level + spread * rng.uniform(-1.0, 1.0, n_moves + 1)
    heights -= heights.mean() - level
    active = 0 if rng.random() < 0.5 else 1
    out = []
    for k, (tk, h) in enumerate(zip(times, heights)):
        x = min(_u(rng, *reach), reachable_forward(h, pelvis) - 0.02)
        if bimanual:
            half = _u(rng, 0.12, 0.2)
            y = _u(rng, -0.1, 0.1)
            left, right = (x, y + half, h), (x, y - half, h)
        else:
            y = _u(rng, 0.05, 0.35) * (1 if active == 0 else -1)
            hand = (x, y, h)
            # the idle hand holds a second target at the same height range, a little closer to the body
            other = (x - _u(rng, 0.05, 0.15), -0.2 if active == 0 else 0.2, h + _u(rng, -0.08, 0.08))
            left, right = (hand, other) if active == 0 else (other, hand)
        hold = _u(rng, 0.1, 0.3) * (times[1] - times[0]) if k < n_moves else 0.0
        out.append(HandWaypoint(float(tk), left, right, hold))
    return tuple(out)


def _manipulation(level: float, rng, name: str) -> Recipe:
    bimanual = rng.random() < 0.5
    pelvis = STAND_HEIGHT - 0.6 * max(0.0, 0.8 - level)
    waypoints = _hand_sequence(level, rng, n_moves=int(rng.integers(2, 4)), reach=(0.25, 0.42), bimanual=bimanual, spread=0.12, pelvis=pelvis)
    p = ManipulationParams(waypoints=waypoints, width=_u(rng, 0.22, 0.3), yaw=_u(rng, -np.pi, np.pi), meta={"bimanual": bimanual})
    return Recipe(manipulation_targets(p, DURATION, CLIP_FPS, name), _asdict(p), calibrate_hands=True)


def _loco_manipulation(level: float, rng, name: str) -> Recipe:
    speed = _u(rng, 0.6, 0.95)
    pelvis = float(np.clip(0.745 - 0.5 * max(0.0, 0.8 - level), 0.68, 0.745))
    gait = GaitParams(
        speed=speed,
        cadence=2.3 + 0.7 * speed + _u(rng, -0.1, 0.1),
        duty=_u(rng, 0.56, 0.62),
        step_width=_u(rng, 0.22, 0.27),
        pelvis_height=pelvis,
        bounce=_u(rng, 0.006, 0.012),
        sway=_u(rng, 0.01, 0.025),
        clearance=_u(rng, 0.05, 0.07),
        turn_rate=_u(rng, -0.3, 0.3) if rng.random() < 0.5 else 0.0,
        lean=_u(rng, 0.02, 0.08),
        pelvis_pitch=0.03 + 0.8 * max(0.0, 0.78 - level),
        pelvis_yaw=_u(rng, 0.01, 0.04),
        arm_swing=0.0,
        heel_off=_u(rng, 0.2, 0.4),
        phase=_u(rng, 0.0, 1.0),
    )
    bimanual = rng.random() < 0.6
    waypoints = _hand_sequence(level, rng, n_moves=int(rng.integers(1, 3)), reach=(0.24, 0.38), bimanual=bimanual, spread=0.06, pelvis=pelvis)
    p = LocoManipulationParams(gait=gait, waypoints=waypoints)
    return Recipe(locomanipulation_targets(p, DURATION, CLIP_FPS, name), _asdict(p) | {"bimanual": bimanual}, calibrate_hands=True)


def shift_hands(recipe: Recipe, dz: float) -> Recipe:
    tg = recipe.targets
    tg2 = replace(tg, hand_pos=tg.hand_pos + np.array([0.0, 0.0, dz]))
    return Recipe(tg2, recipe.params, recipe.calibrate_hands)


def _asdict(obj) -> dict:
    from dataclasses import asdict, is_dataclass

    def clean(v):
        if is_dataclass(v):
            return {k: clean(x) for k, x in asdict(v).items()}
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, (np.floating, np.integer)):
            return v.item()
        return v

    return clean(obj)
