"""From one frame of human key points to G1 link targets: scaling, heading, foot contact, floor.

`TargetBuilder` holds the little state this needs between frames (previous foot positions for
speeds, the horizontal drift that keeps planted feet still) so streaming and offline retargeting
build identical targets. Headings come from each frame's own hips and shoulders, never from an
offset taken at the first frame, so a bad first frame cannot turn the robot round.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omniclone.retarget.calibration import MID_HIP, MID_SHOULDER, Calibration, g1_proportions, scale_keypoints
from omniclone.retarget.feet import ContactThresholds, contact_weight, sole_geometry
from omniclone.retarget.skeleton import KP

_Z = np.array([0.0, 0.0, 1.0])
SIDES = ("left", "right")


@dataclass
class Targets:
    """World targets for one frame: positions of G1 links, orientations (3, 3) of frames, foot contact weights."""

    positions: dict[str, np.ndarray]  # G1 link -> (3,)
    orientations: dict[str, np.ndarray]  # G1 link -> (3, 3)
    contact: np.ndarray  # (2,) left, right in [0, 1]
    heading: float  # rad, pelvis yaw


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.sqrt(v @ v))
    return v / n if n > 1e-9 else v


def frame_from_y_and_z(y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Rotation whose y axis is `y` and whose z axis is `z` made orthogonal to it (x = y cross z)."""
    y = _unit(y)
    z = _unit(z - (z @ y) * y)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=1)


def _yaw_pitch(yaw: float, pitch: float) -> np.ndarray:
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    return np.array([[cy * cp, -sy, cy * sp], [sy * cp, cy, sy * sp], [-sp, 0.0, cp]])


def _blend_angle(a: float, b: float, t: float) -> float:
    """Angle a turned towards b by fraction t along the shorter way."""
    d = (b - a + np.pi) % (2 * np.pi) - np.pi
    return a + t * d


def sole_depth(R_foot: np.ndarray) -> float:
    """How far below the ankle-roll link origin the lowest sole point lies for a foot orientation (3, 3)."""
    sole = sole_geometry()
    return float(-(sole.centres @ R_foot[2]).min() + sole.radius)


class TargetBuilder:
    """Scaled, floor-consistent G1 targets from human key points, one frame after another."""

    def __init__(
        self,
        calibration: Calibration,
        *,
        pelvis_tilt_share: float = 0.5,
        contact: ContactThresholds = ContactThresholds(),
        swing_clearance: float = 0.03,
        release_time: float = 0.15,
        contact_ramp_time: float = 0.08,
    ):
        self.cal = calibration
        self.g1 = g1_proportions()
        self.tilt_share = pelvis_tilt_share
        self.thresholds = contact
        self.swing_clearance = swing_clearance  # m a lifted robot foot keeps at least above the floor
        self.release_time = release_time  # s over which a released foot's lock offset fades
        self.contact_ramp_time = contact_ramp_time  # s a contact weight takes at least to go from 0 to 1
        self._contact: np.ndarray | None = None
        self.drift = np.zeros(2)
        self.foot_lock = np.zeros((2, 2))  # per-foot offsets that hold each planted foot when both are down
        self._foot_yaw: np.ndarray | None = None  # (2,) the feet's heading targets, held while planted
        self._prev_human_feet: np.ndarray | None = None  # (2, 3)
        self._prev_free_feet: np.ndarray | None = None  # (2, 2) scaled ankle xy before drift

    def build(self, k: np.ndarray, dt: float | None) -> Targets:
        """Targets for key points `k` (K, 3), `dt` seconds after the previous frame (None for the first)."""
        cal, g1 = self.cal, self.g1
        mid_hip = 0.5 * (k[KP["left_hip"]] + k[KP["right_hip"]])
        anchor = np.empty(3)
        anchor[:2] = cal.origin_xy + cal.leg_scale * (mid_hip[:2] - cal.origin_xy)
        anchor[2] = g1.ankle_height + cal.leg_scale * (mid_hip[2] - cal.ankle_height)
        p = scale_keypoints(k, cal, anchor)

        # foot contact of the human
        feet = np.stack([k[KP["left_ankle"]], k[KP["right_ankle"]]])
        toes = np.stack([k[KP["left_toe"]], k[KP["right_toe"]]])
        clearance = feet[:, 2] - cal.ankle_height
        if np.isfinite(cal.toe_height):
            clearance = np.fmin(clearance, toes[:, 2] - cal.toe_height)
        if self._prev_human_feet is None or not dt:
            speed = np.zeros(2)
        else:
            speed = np.linalg.norm(feet[:, :2] - self._prev_human_feet[:, :2], axis=1) / dt
        self._prev_human_feet = feet
        # judged at the robot's scale, so operators of any size plant their feet at the same moments
        contact = contact_weight(cal.leg_scale * clearance, cal.leg_scale * speed, self.thresholds)
        if self._contact is not None and dt:
            step = dt / self.contact_ramp_time
            contact = np.clip(contact, self._contact - step, self._contact + step)
        self._contact = contact

        # planted feet stay put: the whole body shifts by what the planted feet's targets would slide
        free = np.stack([p["left_ankle"][:2], p["right_ankle"][:2]])
        if self._prev_free_feet is not None:
            slide = free - self._prev_free_feet
            total = float(contact.sum())
            step = -(contact[:, None] * slide).sum(axis=0) / max(total, 1.0) if total > 0 else np.zeros(2)
            self.drift += step
            # what the common shift leaves of each planted foot's slide is held per foot, and fades once lifted
            fade = min(1.0, (dt or 0.0) / self.release_time)
            self.foot_lock += -contact[:, None] * (slide + step) - ((1.0 - contact) * fade)[:, None] * self.foot_lock
        self._prev_free_feet = free
        shift = np.array([self.drift[0], self.drift[1], 0.0])

        pos: dict[str, np.ndarray] = {}
        ori: dict[str, np.ndarray] = {}
        lateral = p["left_hip"] - p["right_hip"]
        trunk = _unit(p[MID_SHOULDER] - p[MID_HIP])
        R_pelvis = frame_from_y_and_z(lateral, (1.0 - self.tilt_share) * _Z + self.tilt_share * trunk)
        R_torso = frame_from_y_and_z(p["left_shoulder"] - p["right_shoulder"], trunk)
        heading = float(np.arctan2(R_pelvis[1, 0], R_pelvis[0, 0]))
        ori["pelvis"] = R_pelvis
        ori["torso_link"] = R_torso
        pos["pelvis"] = anchor + shift + R_pelvis @ g1.pelvis_offset
        for name, link in (("knee", "knee_link"), ("shoulder", "shoulder_roll_link"), ("elbow", "elbow_link"), ("wrist", "wrist_yaw_link")):
            for s in SIDES:
                pos[f"{s}_{link}"] = p[f"{s}_{name}"] + shift
        foot_yaw = np.empty(2)
        for f, s in enumerate(SIDES):
            toe_vec = p[f"{s}_toe"] - p[f"{s}_ankle"]
            yaw, pitch = heading, 0.0
            if np.all(np.isfinite(toe_vec)):
                flat = float(np.hypot(toe_vec[0], toe_vec[1]))
                # a foot pointing steeply down has no reliable heading of its own: lean on the pelvis's
                trust = float(np.clip((flat / max(float(np.linalg.norm(toe_vec)), 1e-9) - 0.3) / 0.4, 0.0, 1.0))
                if trust > 0:
                    yaw = _blend_angle(heading, float(np.arctan2(toe_vec[1], toe_vec[0])), trust)
                elevation = float(np.arctan2(toe_vec[2], flat))
                pitch = -(elevation - cal.toe_pitch[f]) * (1.0 - contact[f])
            if self._foot_yaw is not None:  # a planted foot does not turn
                yaw = _blend_angle(float(self._foot_yaw[f]), yaw, 1.0 - float(contact[f]))
            foot_yaw[f] = yaw
            R_foot = _yaw_pitch(yaw, pitch)
            ori[f"{s}_ankle_roll_link"] = R_foot
            ankle = p[f"{s}_ankle"] + shift
            ankle[:2] += self.foot_lock[f]
            lift = max(0.0, float(clearance[f])) if np.isfinite(clearance[f]) else 0.0
            # the ankle height that puts this foot's lowest sole point on the floor, then the human's lift
            ankle[2] = sole_depth(R_foot) + max(cal.leg_scale * lift, self.swing_clearance) * (1.0 - contact[f])
            pos[f"{s}_ankle_roll_link"] = ankle
        self._foot_yaw = foot_yaw
        return Targets(pos, ori, contact, heading)
