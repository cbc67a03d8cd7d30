"""From one frame of human key points to G1 link targets: scaling, heading, foot contact, floor.

`TargetBuilder` holds the little state this needs between frames (previous foot positions for
speeds, the horizontal drift that keeps planted feet still) so streaming and offline retargeting
build identical targets. Headings come from each frame's own hips and shoulders, never from an
offset taken at the first frame, so a bad first frame cannot turn the robot round.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from omniclone.retarget.calibration import MID_HIP, MID_SHOULDER, Calibration, g1_proportions, scale_keypoints, scaling_matrix
from omniclone.retarget.feet import ContactThresholds, contact_weight, sole_geometry
from omniclone.retarget.skeleton import KP

SIDES = ("left", "right")
_FEET_KP = [KP[f"{s}_{point}"] for s in SIDES for point in ("ankle", "toe")]  # (2 feet x ankle, toe) rows of the key points
# G1 links that follow a scaled key point (shifted with the planted feet), and the key point
_FOLLOWERS = tuple((f"{s}_{link}", f"{s}_{name}") for name, link in (("knee", "knee_link"), ("shoulder", "shoulder_roll_link"),
                                                                       ("elbow", "elbow_link"), ("wrist", "wrist_yaw_link")) for s in SIDES)


@dataclass
class Targets:
    """World targets for one frame: positions of G1 links, orientations (3, 3) of frames, foot contact weights."""

    positions: dict[str, np.ndarray]  # G1 link -> (3,)
    orientations: dict[str, np.ndarray]  # G1 link -> (3, 3)
    contact: np.ndarray  # (2,) left, right in [0, 1]
    heading: float  # rad, pelvis yaw


def _unit(v: tuple[float, float, float]) -> tuple[float, float, float]:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return (v[0] / n, v[1] / n, v[2] / n) if n > 1e-9 else v


def frame_from_y_and_z(y, z) -> np.ndarray:
    """Rotation whose y axis is `y` and whose z axis is `z` made orthogonal to it (x = y cross z); 3-vectors as
    arrays or float triples (3-vector algebra in plain floats is cheaper than numpy's per-call cost)."""
    y0, y1, y2 = _unit(tuple(y.tolist()) if isinstance(y, np.ndarray) else y)
    z0, z1, z2 = z.tolist() if isinstance(z, np.ndarray) else z
    d = z0 * y0 + z1 * y1 + z2 * y2
    z0, z1, z2 = _unit((z0 - d * y0, z1 - d * y1, z2 - d * y2))
    return np.array([[y1 * z2 - y2 * z1, y0, z0], [y2 * z0 - y0 * z2, y1, z1], [y0 * z1 - y1 * z0, y2, z2]])


def _yaw_pitch(yaw: float, pitch: float) -> np.ndarray:
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    return np.array([[cy * cp, -sy, cy * sp], [sy * cp, cy, sy * sp], [-sp, 0.0, cp]])


def _wrap(angle: float) -> float:
    """The angle in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def sole_on_floor(R_foot: np.ndarray) -> tuple[float, tuple[float, float]]:
    """For a foot orientation (3, 3): how far below the ankle-roll link origin its lowest sole point lies,
    and how far (x, y) that point moves horizontally compared with the foot lying flat at the same heading:
    what the ankle must move by so a foot rolling on its toe or heel keeps its contact point still."""
    radius, centres = _sole_points()
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R_foot.tolist()  # plain floats: cheaper per frame
    lowest, height = None, math.inf
    for x, y, z in centres:
        h = x * r20 + y * r21 + z * r22
        if h < height:
            lowest, height = (x, y, z), h
    x, y, z = lowest
    yaw = math.atan2(r10, r00)
    c, s = math.cos(yaw), math.sin(yaw)
    return radius - height, (r00 * x + r01 * y + r02 * z - (c * x - s * y), r10 * x + r11 * y + r12 * z - (s * x + c * y))


@lru_cache(maxsize=1)
def _sole_points() -> tuple[float, list[list[float]]]:
    """`sole_geometry()` as plain floats: radius, sphere centres."""
    sole = sole_geometry()
    return sole.radius, sole.centres.tolist()


@dataclass(frozen=True)
class FootConfig:
    """How robot foot targets follow the human's through contact (times in s, angles in rad, rates in rad/s)."""

    swing_clearance: float = 0.03  # m a lifted robot foot keeps at least above the floor
    contact_ramp_time: float = 0.08  # a contact weight takes at least this long to go from 0 to 1
    release_time: float = 0.15  # time constant over which a lifted foot's position and heading offsets fade
    flat_pitch: float = 0.15  # human foot pitch a planted robot foot ignores (it stays flat within this band)
    catch_up_rate: float = 2.5  # a lifted foot's heading offset fades at most this fast


class TargetBuilder:
    """Scaled, floor-consistent G1 targets from human key points, one frame after another.

    Foot contact only moves weights and offsets, never a target outright: a planted foot keeps its
    contact point and heading through offsets that fade once it lifts (`release_time`), and its
    pitch follows the human's beyond a small flat band, rolling about the sole's toe or heel, so
    touch-down and lift-off leave nothing to catch up on.
    """

    def __init__(
        self,
        calibration: Calibration,
        *,
        pelvis_tilt_share: float = 0.5,
        contact: ContactThresholds = ContactThresholds(),
        feet: FootConfig = FootConfig(),
    ):
        self.cal = calibration
        self._scaling = scaling_matrix(calibration)
        self.g1 = g1_proportions()
        self.tilt_share = pelvis_tilt_share
        self.thresholds = contact
        self.feet = feet
        self._contact: np.ndarray | None = None
        # (plain floats: they change by a few scalar steps a frame, where numpy's per-call cost dominates)
        self.drift = [0.0, 0.0]  # horizontal shift (m) of the whole body that keeps the planted feet still
        self.foot_lock = [[0.0, 0.0], [0.0, 0.0]]  # per-foot offsets that hold each planted foot's contact point
        self.yaw_lock = [0.0, 0.0]  # per-foot heading offsets that keep a planted foot from turning
        self._prev_human_yaw: list[float] | None = None  # each foot's
        self._prev_human_feet: list | None = None  # (2, 2, 3) nested lists: ankle and toe of each foot
        self._toe_pitch = np.asarray(calibration.toe_pitch, dtype=np.float64).tolist()
        self._prev_free_feet: list[tuple[float, float]] | None = None  # each foot's scaled contact point xy before drift

    def _contact_weights(self, feet: list, dt: float | None) -> tuple[np.ndarray, np.ndarray]:
        """Contact weight of each foot and its clearance (m, human), from ankle and toe points (2, 2, 3).

        A foot is planted when its ankle or its toe is low and slow, so rolling onto the toes or
        onto the heel keeps it planted; the weight changes by at most dt / contact_ramp_time a frame.
        `feet` as nested lists of floats: this is scalar math over 2 feet x (ankle, toe), where numpy's per-call
        cost would dominate.
        """
        cal, th = self.cal, self.thresholds
        before = self._prev_human_feet if dt else None
        self._prev_human_feet = rows = feet
        ramp = dt / self.feet.contact_ramp_time if self._contact is not None and dt else None
        contact, clearance = np.empty(2), np.empty(2)
        for f in range(2):
            weight, low_point = None, None
            for j, rest in enumerate((cal.ankle_height, cal.toe_height)):
                x, y, z = rows[f][j]
                c = z - rest
                if math.isnan(c):
                    continue  # a rig without toes: the ankle's alone
                speed = math.hypot(x - before[f][j][0], y - before[f][j][1]) / dt if before is not None else 0.0
                # judged at the robot's scale, so operators of any size plant their feet at the same moments
                w = contact_weight(cal.leg_scale * c, cal.leg_scale * speed, th)
                weight = w if weight is None else max(weight, w)
                low_point = c if low_point is None else min(low_point, c)
            weight = math.nan if weight is None else weight
            if ramp is not None:
                last = self._contact[f]
                weight = min(max(weight, last - ramp), last + ramp)
            contact[f] = weight
            clearance[f] = math.nan if low_point is None else low_point
        self._contact = contact.tolist()
        return contact, clearance

    def _foot_orientations(self, p: dict[str, np.ndarray], heading: float, contact: list[float], dt: float | None) -> list[np.ndarray]:
        """Each foot's target orientation: the human foot's heading and pitch, held and flattened while planted."""
        cfg = self.feet
        dt = dt or 0.0
        fade = min(1.0, dt / cfg.release_time)
        human_yaw = [0.0, 0.0]
        out = []
        for f, s in enumerate(SIDES):
            tx, ty, tz = (p[f"{s}_toe"] - p[f"{s}_ankle"]).tolist()  # scalar math in plain floats: cheaper per frame
            yaw, pitch = heading, 0.0
            if math.isfinite(tx + ty + tz):
                flat = math.hypot(tx, ty)
                # a foot pointing steeply down has no reliable heading of its own: lean on the pelvis's,
                # blending directions as vectors so a toe spinning about the vertical cannot flip the result
                trust = min(1.0, max(0.0, (flat / max(math.hypot(flat, tz), 1e-9) - 0.35) / 0.4))
                if trust > 0:
                    trust = trust * trust * (3.0 - 2.0 * trust)
                    dx = trust * tx / flat + (1.0 - trust) * math.cos(heading)
                    dy = trust * ty / flat + (1.0 - trust) * math.sin(heading)
                    yaw = math.atan2(dy, dx)
                pitch = -(math.atan2(tz, flat) - self._toe_pitch[f])
            human_yaw[f] = yaw
            c = contact[f]
            if self._prev_human_yaw is not None:
                # a planted foot holds its heading against the human's turn (turning it would slide the sole);
                # a lifted one turns back to the human's, never faster than catch_up_rate
                lock = self.yaw_lock[f] - c * _wrap(yaw - self._prev_human_yaw[f])
                relax = (1.0 - c) * fade * lock
                self.yaw_lock[f] = lock - min(cfg.catch_up_rate * dt, max(-cfg.catch_up_rate * dt, relax))
            # within the flat band a planted foot stays flat; beyond it, it rolls onto its toe or heel
            pitch -= c * min(cfg.flat_pitch, max(-cfg.flat_pitch, pitch))
            out.append(_yaw_pitch(yaw + self.yaw_lock[f], pitch))
        self._prev_human_yaw = human_yaw
        return out

    def build(self, k: np.ndarray, dt: float | None) -> Targets:
        """Targets for key points `k` (K, 3), `dt` seconds after the previous frame (None for the first)."""
        cal, g1 = self.cal, self.g1
        mid_hip = 0.5 * (k[KP["left_hip"]] + k[KP["right_hip"]])
        anchor = np.empty(3)
        anchor[:2] = cal.origin_xy + cal.leg_scale * (mid_hip[:2] - cal.origin_xy)
        anchor[2] = g1.ankle_height + cal.leg_scale * (mid_hip[2] - cal.ankle_height)
        p = scale_keypoints(k, cal, anchor, self._scaling)

        ankle_toe = k[_FEET_KP].tolist()
        contact, clearance = self._contact_weights([ankle_toe[0:2], ankle_toe[2:4]], dt)

        pos: dict[str, np.ndarray] = {}
        ori: dict[str, np.ndarray] = {}
        lateral = p["left_hip"] - p["right_hip"]
        trunk = _unit(tuple((p[MID_SHOULDER] - p[MID_HIP]).tolist()))
        share = self.tilt_share
        R_pelvis = frame_from_y_and_z(lateral, (share * trunk[0], share * trunk[1], (1.0 - share) + share * trunk[2]))
        R_torso = frame_from_y_and_z(p["left_shoulder"] - p["right_shoulder"], trunk)
        heading = math.atan2(float(R_pelvis[1, 0]), float(R_pelvis[0, 0]))
        weights = contact.tolist()
        R_feet = self._foot_orientations(p, heading, weights, dt)

        # planted feet stay put: the whole body shifts by what the planted feet's contact points would slide
        on_floor = [sole_on_floor(R) for R in R_feet]
        ankles = [p[f"{s}_ankle"].tolist() for s in SIDES]
        free = [(ax + dx, ay + dy) for (ax, ay, _), (_, (dx, dy)) in zip(ankles, on_floor)]
        if self._prev_free_feet is not None:
            slide = [(x - px, y - py) for (x, y), (px, py) in zip(free, self._prev_free_feet)]
            total = weights[0] + weights[1]
            step = (0.0, 0.0)
            if total > 0:
                step = tuple(-(weights[0] * slide[0][a] + weights[1] * slide[1][a]) / max(total, 1.0) for a in range(2))
            self.drift = [self.drift[0] + step[0], self.drift[1] + step[1]]
            # what the common shift leaves of each planted foot's slide is held per foot, and fades once lifted
            fade = min(1.0, (dt or 0.0) / self.feet.release_time)
            for f, c in enumerate(weights):
                lock = self.foot_lock[f]
                for a in range(2):
                    lock[a] = lock[a] + (-c * (slide[f][a] + step[a]) - ((1.0 - c) * fade) * lock[a])
        self._prev_free_feet = free
        d0, d1 = self.drift
        shift = np.array([d0, d1, 0.0])

        ori["pelvis"] = R_pelvis
        ori["torso_link"] = R_torso
        pos["pelvis"] = anchor + shift + R_pelvis @ g1.pelvis_offset
        for link, point in _FOLLOWERS:
            pos[link] = p[point] + shift
        for f, (s, clear) in enumerate(zip(SIDES, clearance.tolist())):
            ori[f"{s}_ankle_roll_link"] = R_feet[f]
            (ax, ay, _), (l0, l1) = ankles[f], self.foot_lock[f]
            lift = max(0.0, clear) if math.isfinite(clear) else 0.0
            # the ankle height that puts this foot's lowest sole point on the floor, then the human's lift
            pos[f"{s}_ankle_roll_link"] = np.array([ax + d0 + l0, ay + d1 + l1,
                                                    on_floor[f][0] + max(cal.leg_scale * lift, self.feet.swing_clearance) * (1.0 - weights[f])])
        return Targets(pos, ori, contact, heading)
