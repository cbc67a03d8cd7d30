"""Check a recorded LeRobot v3.0 dataset before it is uploaded: every file, frame count and timestamp.

`validate_dataset(root)` returns the problems found (each naming its file and what was expected)
and the exact list of files an upload must send — metadata, and the data and video files the
episode index refers to — leaving out what a recorder may leave behind (staging and temporary
folders of an interrupted session, PNG frames). With `repair`, a missing `meta/modality.json` of an
`omniclone_g1` dataset (LeRobot's `lerobot-edit-dataset` writes none) is regenerated from
`meta/info.json` first, and the report says so.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import av
import numpy as np
import pyarrow.parquet as pq

from omniclone.collect.config_omniclone_g1 import ROBOT_TYPE
from omniclone.collect.layout import ACTION_NAMES, STATE_DIM, STATE_NAMES

TIMESTAMP_TOLERANCE_S = 1e-4
META_FILES = ("meta/info.json", "meta/stats.json", "meta/tasks.parquet")
MODALITY_FILE = "meta/modality.json"


@dataclass
class DatasetReport:
    root: Path
    episodes: int = 0
    frames: int = 0
    fps: float = 0.0
    robot_type: str | None = None
    files: list[str] = field(default_factory=list)  # relative paths an upload sends
    ignored: list[str] = field(default_factory=list)  # present but not part of the dataset
    errors: list[str] = field(default_factory=list)
    repaired: list[str] = field(default_factory=list)  # what `repair` fixed

    @property
    def ok(self) -> bool:
        return not self.errors

    @property
    def total_bytes(self) -> int:
        return sum((self.root / f).stat().st_size for f in self.files if (self.root / f).is_file())


def _video_frames(path: Path) -> tuple[int, float]:
    """(frame count, duration s) of the first video stream."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        frames = stream.frames
        if not frames:
            frames = sum(1 for packet in container.demux(stream) if packet.size)
        duration = float(stream.duration * stream.time_base) if stream.duration else float(container.duration or 0) / 1e6
    return int(frames), duration


def validate_dataset(root: str | Path, *, repair: bool = False) -> DatasetReport:
    from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata

    root = Path(root)
    report = DatasetReport(root)
    err = report.errors.append
    if not (root / "meta" / "info.json").is_file():
        err(f"{root}/meta/info.json: missing (is {root} a LeRobot dataset?)")
        return report
    try:
        info = json.loads((root / "meta" / "info.json").read_text())
    except (OSError, json.JSONDecodeError) as exc:
        err(f"{root}/meta/info.json: unreadable ({exc})")
        return report
    if info.get("codebase_version") != "v3.0":
        err(f"meta/info.json: codebase_version {info.get('codebase_version')!r}, expected 'v3.0'")
        return report
    for rel in META_FILES:
        if not (root / rel).is_file():
            err(f"{rel}: missing")
    try:
        meta = LeRobotDatasetMetadata("local/validate", root=root)
    except Exception as exc:  # anything LeRobot cannot load is an error of the dataset
        err(f"LeRobot cannot load the metadata of {root}: {exc}")
        return report
    report.robot_type, report.fps, report.episodes = meta.robot_type, meta.fps, meta.total_episodes
    report.files += [rel for rel in META_FILES if (root / rel).is_file()]
    if meta.total_episodes == 0 or meta.episodes is None:
        err("the dataset has no episodes")
        return report
    episodes = meta.episodes
    if len(episodes) != meta.total_episodes:
        err(f"meta/episodes: {len(episodes)} rows, but meta/info.json says total_episodes={meta.total_episodes}")
    report.files += sorted(str(p.relative_to(root)) for p in (root / "meta" / "episodes").glob("*/*.parquet"))

    _check_features(meta, report)
    if repair and not report.errors and meta.robot_type == ROBOT_TYPE and not (root / MODALITY_FILE).is_file():
        from omniclone.collect.durable import write_modality

        write_modality(root, meta.video_keys)
        report.repaired.append(f"{MODALITY_FILE}: was missing, regenerated from meta/info.json")
    _check_modality(meta, report)

    data_files: dict[str, list[int]] = {}
    video_files: dict[str, list[int]] = {}
    expected_start = 0
    for i in range(len(episodes)):
        ep = episodes[i]
        if int(ep["episode_index"]) != i:
            err(f"meta/episodes: row {i} holds episode {ep['episode_index']}")
        if int(ep["dataset_from_index"]) != expected_start:
            err(f"meta/episodes: episode {i} starts at frame {ep['dataset_from_index']}, expected {expected_start}")
        expected_start = int(ep["dataset_to_index"])
        data_files.setdefault(str(meta.get_data_file_path(i)), []).append(i)
        for key in meta.video_keys:
            video_files.setdefault(str(meta.get_video_file_path(i, key)), []).append(i)
    if expected_start != meta.total_frames:
        err(f"meta/episodes cover {expected_start} frames, meta/info.json says total_frames={meta.total_frames}")
    report.frames = meta.total_frames

    for rel, eps in sorted(data_files.items()):
        _check_data_file(root, rel, eps, episodes, meta.fps, report)
    for rel, eps in sorted(video_files.items()):
        _check_video_file(root, rel, eps, episodes, meta, report)

    listed = set(report.files)
    for path in sorted(root.rglob("*")):
        rel = str(path.relative_to(root))
        if path.is_file() and rel not in listed and rel != MODALITY_FILE:
            report.ignored.append(rel)
    if (root / MODALITY_FILE).is_file():
        report.files.append(MODALITY_FILE)
    return report


def _check_features(meta, report: DatasetReport) -> None:
    if meta.robot_type != ROBOT_TYPE:
        return
    for key, names in (("observation.state", STATE_NAMES), ("action", ACTION_NAMES)):
        ft = meta.features.get(key)
        if ft is None:
            report.errors.append(f"meta/info.json: feature {key!r} missing")
        elif tuple(ft.get("names") or ()) != names or tuple(ft["shape"]) != (STATE_DIM,):
            report.errors.append(f"meta/info.json: feature {key!r} is not the omniclone_g1 layout ({STATE_DIM} named values)")


def _check_modality(meta, report: DatasetReport) -> None:
    path = report.root / MODALITY_FILE
    if not path.is_file():
        if meta.robot_type == ROBOT_TYPE:
            report.errors.append(f"{MODALITY_FILE}: missing (GR00T post-training needs it)")
        return
    try:
        modality = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        report.errors.append(f"{MODALITY_FILE}: not JSON ({exc})")
        return
    for section, key in (("state", "observation.state"), ("action", "action")):
        dim = meta.features.get(key, {}).get("shape", (0,))[0]
        covered = np.zeros(dim, dtype=int)
        for name, part in modality.get(section, {}).items():
            start, end = part.get("start"), part.get("end")
            if not (isinstance(start, int) and isinstance(end, int) and 0 <= start < end <= dim):
                report.errors.append(f"{MODALITY_FILE}: {section}.{name} = [{start}, {end}) is outside {key} (size {dim})")
                continue
            covered[start:end] += 1
        if dim and (covered != 1).any():
            report.errors.append(f"{MODALITY_FILE}: {section} groups do not cover {key} exactly once")
    for name, part in modality.get("video", {}).items():
        if part.get("original_key") not in meta.video_keys:
            report.errors.append(f"{MODALITY_FILE}: video.{name} refers to {part.get('original_key')!r}, not a video feature")


def _check_data_file(root: Path, rel: str, eps: list[int], episodes, fps: float, report: DatasetReport) -> None:
    path = root / rel
    if not path.is_file():
        report.errors.append(f"{rel}: missing (episodes {eps})")
        return
    try:
        table = pq.read_table(path, columns=["episode_index", "frame_index", "timestamp", "index"])
    except Exception as exc:
        report.errors.append(f"{rel}: unreadable parquet ({exc})")
        return
    report.files.append(rel)
    ep_col = table["episode_index"].to_numpy()
    for i in eps:
        ep = episodes[i]
        rows = ep_col == i
        n = int(ep["length"])
        if rows.sum() != n:
            report.errors.append(f"{rel}: episode {i} has {int(rows.sum())} rows, expected {n}")
            continue
        frame_index = table["frame_index"].to_numpy()[rows]
        ts = table["timestamp"].to_numpy()[rows].astype(np.float64)
        if not np.array_equal(frame_index, np.arange(n)):
            report.errors.append(f"{rel}: episode {i} frame_index is not 0..{n - 1}")
        worst = float(np.max(np.abs(ts - np.arange(n) / fps))) if n else 0.0
        if worst > TIMESTAMP_TOLERANCE_S:
            report.errors.append(f"{rel}: episode {i} timestamps are off the 1/{fps:g} s grid by up to {worst:.2e} s")
        index = table["index"].to_numpy()[rows]
        if n and (index[0] != int(ep["dataset_from_index"]) or index[-1] != int(ep["dataset_to_index"]) - 1):
            report.errors.append(f"{rel}: episode {i} global index {index[0]}..{index[-1]} disagrees with meta/episodes")


def _check_video_file(root: Path, rel: str, eps: list[int], episodes, meta, report: DatasetReport) -> None:
    path = root / rel
    if not path.is_file():
        report.errors.append(f"{rel}: missing (episodes {eps})")
        return
    try:
        frames, duration = _video_frames(path)
    except Exception as exc:
        report.errors.append(f"{rel}: unreadable video ({exc})")
        return
    report.files.append(rel)
    key = rel.split("/")[1]
    expected = sum(int(episodes[i]["length"]) for i in eps)
    if frames != expected:
        report.errors.append(f"{rel}: {frames} video frames, expected {expected} (episodes {eps})")
    end = max(float(episodes[i][f"videos/{key}/to_timestamp"]) for i in eps)
    if end > duration + 1.0 / meta.fps + TIMESTAMP_TOLERANCE_S:
        report.errors.append(f"{rel}: lasts {duration:.3f} s but meta/episodes reaches {end:.3f} s")
