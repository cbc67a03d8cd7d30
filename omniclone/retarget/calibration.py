"""Subject-agnostic scaling: the operator's segment lengths from one calibration frame, against the G1's.

`calibrate` measures the human's bones in one frame (standing, both feet on the floor) and divides
the G1's matching lengths by them. `scale_keypoints` then rebuilds every later frame down the
key-point tree with those factors: each human segment keeps its direction and takes the G1's
length, so operators of any size and proportions map onto the same robot motion. Nothing per
operator is typed in.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from functools import lru_cache

import numpy as np

from omniclone.embodiment.bodies import BODY_INDEX
from omniclone.embodiment.kinematics import g1_kinematics
from omniclone.retarget.feet import lowest_sole_points
from omniclone.retarget.skeleton import G1_TARGET_OF_KEYPOINT, KP, REQUIRED_KEYPOINTS

MID_HIP = "mid_hip"
MID_SHOULDER = "mid_shoulder"

# (parent, child) down the key-point tree from the mid-hip anchor; the G1 length of each comes from
# `g1_segment_lengths`. mid_hip and mid_shoulder are the midpoints of the hips and of the shoulders.
SEGMENTS: tuple[tuple[str, str], ...] = (
    (MID_HIP, "left_hip"),
    (MID_HIP, "right_hip"),
    ("left_hip", "left_knee"),
    ("right_hip", "right_knee"),
    ("left_knee", "left_ankle"),
    ("right_knee", "right_ankle"),
    ("left_ankle", "left_toe"),
    ("right_ankle", "right_toe"),
    (MID_HIP, MID_SHOULDER),
    (MID_SHOULDER, "neck"),
    ("neck", "head"),
    (MID_SHOULDER, "left_shoulder"),
    (MID_SHOULDER, "right_shoulder"),
    ("left_shoulder", "left_elbow"),
    ("right_shoulder", "right_elbow"),
    ("left_elbow", "left_wrist"),
    ("right_elbow", "right_wrist"),
)
# Segments without a G1 counterpart take the scale of the segment named here.
_SCALE_LIKE = {("left_ankle", "left_toe"): ("left_knee", "left_ankle"), ("right_ankle", "right_toe"): ("right_knee", "right_ankle"),
               (MID_SHOULDER, "neck"): (MID_HIP, MID_SHOULDER), ("neck", "head"): (MID_HIP, MID_SHOULDER)}


@dataclass(frozen=True)
class G1Proportions:
    """The G1 standing straight (all joints zero) on a floor at z = 0: lengths (m) the human is scaled to."""

    segment_length: dict[tuple[str, str], float]
    ankle_height: float  # ankle-roll link origin above the floor with the sole flat
    hip_height: float  # mid hip-roll link above the floor
    pelvis_offset: np.ndarray  # pelvis origin minus mid hip-roll, in the pelvis frame

    @property
    def leg_length(self) -> float:
        return self.segment_length[("left_hip", "left_knee")] + self.segment_length[("left_knee", "left_ankle")]


_G1_POINT = {kp: link for kp, link in G1_TARGET_OF_KEYPOINT.items() if link is not None}


@lru_cache(maxsize=1)
def g1_proportions() -> G1Proportions:
    """Measured by forward kinematics of the G1 model (one definition of the robot: its MJCF)."""
    kin = g1_kinematics()
    pos, quat = kin.fk(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(29))
    feet = [BODY_INDEX["left_ankle_roll_link"], BODY_INDEX["right_ankle_roll_link"]]
    floor = float(lowest_sole_points(pos[feet], quat[feet]).min())
    pos = pos - np.array([0.0, 0.0, floor])
    point = {kp: pos[BODY_INDEX[link]] for kp, link in _G1_POINT.items()}
    point[MID_HIP] = 0.5 * (point["left_hip"] + point["right_hip"])
    point[MID_SHOULDER] = 0.5 * (point["left_shoulder"] + point["right_shoulder"])
    lengths = {}
    for seg in SEGMENTS:
        if seg in _SCALE_LIKE:
            continue
        a, b = seg
        lengths[seg] = float(np.linalg.norm(point[b] - point[a]))
    return G1Proportions(
        segment_length=lengths,
        ankle_height=float(point["left_ankle"][2]),
        hip_height=float(point[MID_HIP][2]),
        pelvis_offset=pos[BODY_INDEX["pelvis"]] - point[MID_HIP],
    )


@dataclass(frozen=True)
class Calibration:
    """Scale factors of one operator against the G1, and where the operator stood when measured."""

    segment_scale: np.ndarray  # (len(SEGMENTS),) G1 length / human length
    leg_scale: float  # scales the root's travel and height changes (G1 leg / human leg)
    ankle_height: float  # the human's ankle above the floor when standing (m, world z of the stream)
    toe_height: float  # likewise for the toe key point (nan when the rig has no toes)
    toe_pitch: np.ndarray  # (2,) elevation (rad) of ankle->toe of each foot standing flat
    origin_xy: np.ndarray  # (2,) the human's mid-hip at calibration: the robot starts above it
    human_lengths: np.ndarray  # (len(SEGMENTS),) m, as measured
    height: float  # the operator's estimated standing height (m), for reports

    @staticmethod
    def identity() -> "Calibration":
        """No calibration: human metres used as they are (scale 1), the human ankle taken at the G1's height."""
        g1 = g1_proportions()
        return Calibration(
            segment_scale=np.ones(len(SEGMENTS)),
            leg_scale=1.0,
            ankle_height=g1.ankle_height,
            toe_height=np.nan,
            toe_pitch=np.zeros(2),
            origin_xy=np.zeros(2),
            human_lengths=np.full(len(SEGMENTS), np.nan),
            height=np.nan,
        )

    def summary(self) -> dict:
        """Plain numbers for clip metadata and reports."""
        d = asdict(self)
        d["segment_scale"] = {f"{a}-{b}": round(float(s), 4) for (a, b), s in zip(SEGMENTS, self.segment_scale)}
        d["human_lengths"] = {f"{a}-{b}": round(float(s), 4) for (a, b), s in zip(SEGMENTS, self.human_lengths)}
        d["toe_pitch"] = [float(v) for v in self.toe_pitch]
        d["origin_xy"] = [float(v) for v in self.origin_xy]
        return {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in d.items()}


def with_midpoints(k: np.ndarray) -> dict[str, np.ndarray]:
    """Key points (..., K, 3) as a name -> (..., 3) map, with mid_hip and mid_shoulder added."""
    from omniclone.retarget.skeleton import KEYPOINTS

    points = {name: k[..., i, :] for i, name in enumerate(KEYPOINTS)}
    points[MID_HIP] = 0.5 * (points["left_hip"] + points["right_hip"])
    points[MID_SHOULDER] = 0.5 * (points["left_shoulder"] + points["right_shoulder"])
    return points


class CalibrationError(ValueError):
    """The calibration frame cannot be measured (missing or degenerate key points)."""


def calibrate(keypoints: np.ndarray) -> Calibration:
    """Scale factors from one frame of key points (K, 3), the operator standing with both feet on the floor."""
    k = np.asarray(keypoints, dtype=np.float64)
    missing = [kp for kp in REQUIRED_KEYPOINTS if not np.all(np.isfinite(k[KP[kp]]))]
    if missing:
        raise CalibrationError(f"calibration frame lacks key points {missing}")
    g1 = g1_proportions()
    p = with_midpoints(k)
    human = np.array([float(np.linalg.norm(p[b] - p[a])) for a, b in SEGMENTS])
    scale = np.empty(len(SEGMENTS))
    for i, seg in enumerate(SEGMENTS):
        ref = _SCALE_LIKE.get(seg, seg)
        j = SEGMENTS.index(ref)
        if not human[j] > 1e-3:
            raise CalibrationError(f"segment {ref[0]}-{ref[1]} has length {human[j]:.4f} m in the calibration frame")
        scale[i] = g1.segment_length[ref] / human[j]
    legs = [human[SEGMENTS.index((f"{s}_hip", f"{s}_knee"))] + human[SEGMENTS.index((f"{s}_knee", f"{s}_ankle"))] for s in ("left", "right")]
    leg_scale = g1.leg_length / float(np.mean(legs))
    ankle_height = float(min(p["left_ankle"][2], p["right_ankle"][2]))
    toes = [p[f"{s}_toe"] - p[f"{s}_ankle"] for s in ("left", "right")]
    toe_height = float(np.nanmin([p["left_toe"][2], p["right_toe"][2]])) if np.all(np.isfinite(toes)) else np.nan
    toe_pitch = np.array([_elevation(t) for t in toes])
    from omniclone.retarget.human import standing_height

    return Calibration(
        segment_scale=scale,
        leg_scale=float(leg_scale),
        ankle_height=ankle_height,
        toe_height=toe_height,
        toe_pitch=np.nan_to_num(toe_pitch),
        origin_xy=p[MID_HIP][:2].copy(),
        human_lengths=human,
        height=standing_height(k),
    )


def _elevation(v: np.ndarray) -> float:
    return float(np.arctan2(v[..., 2], np.linalg.norm(v[..., :2], axis=-1)))


def _segment_tree():
    """Point names (key points, then mid_hip and mid_shoulder), each segment's parent and child point index,
    and the 0/1 matrix (points, segments) of the segments on the path from mid_hip down to each point."""
    from omniclone.retarget.skeleton import KEYPOINTS

    names = (*KEYPOINTS, MID_HIP, MID_SHOULDER)
    index = {n: i for i, n in enumerate(names)}
    parent = np.array([index[a] for a, _ in SEGMENTS])
    child = np.array([index[b] for _, b in SEGMENTS])
    path = np.zeros((len(names), len(SEGMENTS)))
    for s, (a, b) in enumerate(SEGMENTS):  # parents come before children in SEGMENTS
        path[index[b]] = path[index[a]]
        path[index[b], s] = 1.0
    return names, parent, child, path


_POINT_NAMES, _SEG_PARENT, _SEG_CHILD, _SEG_PATH = _segment_tree()
_N_KP = len(_POINT_NAMES) - 2


def scaling_matrix(cal: Calibration) -> np.ndarray:
    """(points, K): `scale_keypoints` as one linear map for a frame with every key point present, points = anchor + M @ k
    (each point is its path's scaled segments, each segment a difference of key points or of their midpoints)."""
    K = _N_KP
    to_points = np.zeros((K + 2, K))
    to_points[:K] = np.eye(K)
    to_points[K, [KP["left_hip"], KP["right_hip"]]] = 0.5
    to_points[K + 1, [KP["left_shoulder"], KP["right_shoulder"]]] = 0.5
    segments = (to_points[_SEG_CHILD] - to_points[_SEG_PARENT]) * cal.segment_scale[:, None]
    return _SEG_PATH @ segments


def scale_keypoints(keypoints: np.ndarray, cal: Calibration, anchor: np.ndarray, matrix: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Key points rebuilt down the tree with the calibrated segment scales, from the mid-hip `anchor` (..., 3).

    Returns name -> (..., 3) for every key point plus mid_hip and mid_shoulder (NaN stays NaN). `matrix`
    (`scaling_matrix(cal)`, kept by the caller) makes a single complete frame one matrix product.
    """
    k = np.asarray(keypoints, dtype=np.float64)
    if matrix is not None and k.ndim == 2 and np.isfinite(k).all():
        return dict(zip(_POINT_NAMES, anchor + matrix @ k))
    hips = k[..., [KP["left_hip"], KP["left_shoulder"]], :] + k[..., [KP["right_hip"], KP["right_shoulder"]], :]
    points = np.concatenate([k, 0.5 * hips], axis=-2)
    # each point = anchor + the scaled segments on its path from mid_hip; a missing segment makes its subtree missing
    seg = (points[..., _SEG_CHILD, :] - points[..., _SEG_PARENT, :]) * cal.segment_scale[:, None]
    missing = ~np.isfinite(seg).all(axis=-1)
    out = np.asarray(anchor, dtype=np.float64)[..., None, :] + _SEG_PATH @ np.where(missing[..., None], 0.0, seg)
    if missing.any():
        out[(missing.astype(np.float64) @ _SEG_PATH.T) > 0] = np.nan
    return {name: out[..., i, :] for i, name in enumerate(_POINT_NAMES)}
