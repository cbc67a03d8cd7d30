"""Export a recorded LeRobot v3.0 dataset in the LeRobot v2.1 layout Isaac-GR00T's `LeRobotEpisodeLoader` reads.

`omniclone_g1` records LeRobot v3.0 (episodes packed into `file-NNN` files, the episode index in
parquet). Isaac-GR00T reads v2.1: one parquet and one mp4 per episode at the paths `info.json`
names, JSON-lines metadata, and `meta/modality.json` + `meta/stats.json` beside them. What
`export_groot` writes (`V21_DATA_PATH` / `V21_VIDEO_PATH`, chunks of `chunks_size` episodes):

    OUT/meta/info.json             codebase_version "v2.1", fps, chunks_size, total_*, splits,
                                   data_path, video_path, features (as recorded)
    OUT/meta/episodes.jsonl        {"episode_index", "tasks": [text], "length"} per episode
    OUT/meta/tasks.jsonl           {"task_index", "task"} per task
    OUT/meta/episodes_stats.jsonl  {"episode_index", "stats": {feature: {min, max, mean, std, count}}}
    OUT/meta/modality.json         the recording's, unchanged
    OUT/meta/stats.json            the recording's, per-dimension statistics only (no "count"): the
                                   loader slices every statistic of a group's original key by the
                                   group's start:end
    OUT/data/chunk-CCC/episode_EEEEEE.parquet              the episode's rows, columns as recorded
    OUT/videos/chunk-CCC/<video key>/episode_EEEEEE.mp4    the episode's video, bytes as recorded

Videos are linked (hard link where the file system allows, else copied), never re-encoded; an
episode whose video shares a file with other episodes (a v3 dataset edited or merged into bigger
files) is refused with its name, as `omniclone_g1` recordings never do that.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq

from omniclone.collect.validate import MODALITY_FILE, validate_dataset

CODEBASE_VERSION: str = "v2.1"
V21_DATA_PATH: str = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
V21_VIDEO_PATH: str = "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"
EPISODE_STATS: tuple[str, ...] = ("min", "max", "mean", "std", "count")  # what v2.1 keeps per episode
TIME_TOLERANCE_S: float = 1e-4


class ExportError(ValueError):
    """A dataset that cannot be exported (the message names the file and why)."""


@dataclass
class ExportReport:
    out: Path
    episodes: int = 0
    frames: int = 0
    files: list[str] = field(default_factory=list)  # relative paths written
    linked_videos: int = 0  # hard links (the rest are copies)


def _json_lines(path: Path, rows: list[dict]) -> None:
    path.write_text("".join(json.dumps(row) + "\n" for row in rows))


def _as_list(value) -> list:
    return np.asarray(value).tolist()


def _link_or_copy(src: Path, dst: Path) -> bool:
    try:
        os.link(src, dst)
        return True
    except OSError:
        shutil.copy2(src, dst)
        return False


def _episode_stats(src: Path) -> dict[int, dict[str, dict[str, list]]]:
    """Per-episode statistics of the v3.0 episode index (its `stats/<feature>/<stat>` columns; LeRobot's loader drops them)."""
    out: dict[int, dict[str, dict[str, list]]] = {}
    for path in sorted((src / "meta" / "episodes").glob("*/*.parquet")):
        table = pq.read_table(path)
        columns = [c for c in table.column_names if c.startswith("stats/")]
        for row in table.select(["episode_index", *columns]).to_pylist():
            stats: dict[str, dict[str, list]] = {}
            for column in columns:
                _, feature, stat = column.split("/", 2)
                if stat in EPISODE_STATS:
                    stats.setdefault(feature, {})[stat] = _as_list(row[column])
            out[int(row["episode_index"])] = stats
    return out


def export_groot(src: str | Path, out: str | Path, *, extra_files: dict[str, str] | None = None,
                 progress: Callable[[int, int], None] | None = None) -> ExportReport:
    """Write `src` (a valid LeRobot v3.0 dataset) to `out` (must not exist) in Isaac-GR00T's v2.1 layout.

    `extra_files`: {relative path: text} written beside it (e.g. the Isaac-GR00T modality config file).
    """
    from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata

    src, out = Path(src), Path(out)
    if out.exists():
        raise ExportError(f"{out} exists: choose a new folder for the export")
    check = validate_dataset(src)
    if not check.ok:
        shown = "; ".join(check.errors[:3]) + ("; ..." if len(check.errors) > 3 else "")
        raise ExportError(f"{src} is not a complete LeRobot v3.0 dataset ({len(check.errors)} problem(s)): {shown}")
    if not (src / MODALITY_FILE).is_file():
        raise ExportError(f"{src}/{MODALITY_FILE}: missing; Isaac-GR00T's loader needs it (record with --robot.type=omniclone_g1)")
    meta = LeRobotDatasetMetadata("local/export", root=src)
    episodes, info = meta.episodes, json.loads((src / "meta" / "info.json").read_text())
    chunks_size = int(info["chunks_size"])
    n_episodes = len(episodes)
    video_keys = list(meta.video_keys)

    # which episodes each video file holds: only files of one episode can be linked as they are
    holders: dict[str, list[int]] = {}
    for i in range(n_episodes):
        for key in video_keys:
            holders.setdefault(str(meta.get_video_file_path(i, key)), []).append(i)
    for i in range(n_episodes):
        for key in video_keys:
            rel = str(meta.get_video_file_path(i, key))
            start = float(episodes[i][f"videos/{key}/from_timestamp"])
            if holders[rel] != [i] or abs(start) > TIME_TOLERANCE_S:
                raise ExportError(f"{rel}: holds episodes {holders[rel]} (episode {i} from {start:.3f} s); only one episode per "
                                  "video file can be exported without re-encoding")

    staging = out.with_name(out.name + ".partial")
    if staging.exists():
        shutil.rmtree(staging)
    (staging / "meta").mkdir(parents=True)
    report = ExportReport(out, episodes=n_episodes, frames=int(meta.total_frames))
    tasks = {int(row.task_index): str(task) for task, row in meta.tasks.iterrows()}
    episode_rows, stats_rows, episode_stats = [], [], _episode_stats(src)
    open_file, table = None, None
    for i in range(n_episodes):
        ep = episodes[i]
        chunk = i // chunks_size
        rel_data = str(meta.get_data_file_path(i))
        if rel_data != open_file:  # a file holds consecutive episodes: one read at a time
            open_file, table = rel_data, pq.read_table(src / rel_data)
        rows = table.filter(pc.equal(table["episode_index"], i))
        length = int(ep["length"])
        if rows.num_rows != length:
            raise ExportError(f"{rel_data}: episode {i} has {rows.num_rows} rows, meta/episodes says {length}")
        data_rel = V21_DATA_PATH.format(episode_chunk=chunk, episode_index=i)
        (staging / data_rel).parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(rows, staging / data_rel)
        report.files.append(data_rel)
        for key in video_keys:
            video_rel = V21_VIDEO_PATH.format(episode_chunk=chunk, video_key=key, episode_index=i)
            (staging / video_rel).parent.mkdir(parents=True, exist_ok=True)
            report.linked_videos += _link_or_copy(src / meta.get_video_file_path(i, key), staging / video_rel)
            report.files.append(video_rel)
        episode_rows.append({"episode_index": i, "tasks": [str(t) for t in ep["tasks"]], "length": length})
        stats_rows.append({"episode_index": i, "stats": episode_stats.get(i, {})})
        if progress is not None:
            progress(i + 1, n_episodes)

    _json_lines(staging / "meta" / "episodes.jsonl", episode_rows)
    _json_lines(staging / "meta" / "tasks.jsonl", [{"task_index": k, "task": v} for k, v in sorted(tasks.items())])
    _json_lines(staging / "meta" / "episodes_stats.jsonl", stats_rows)
    shutil.copy2(src / MODALITY_FILE, staging / MODALITY_FILE)
    recorded_stats = json.loads((src / "meta" / "stats.json").read_text())
    stats = {feature: {s: v for s, v in values.items() if s != "count"} for feature, values in recorded_stats.items()}
    (staging / "meta" / "stats.json").write_text(json.dumps(stats, indent=2))
    features = json.loads(json.dumps(info["features"]))
    for key in video_keys:  # v2.1 spells the depth flag with the video. prefix
        extra = features[key].setdefault("info", {})
        extra.setdefault("video.is_depth_map", bool(extra.pop("is_depth_map", False)))
    v21 = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": info.get("robot_type"),
        "total_episodes": n_episodes,
        "total_frames": int(meta.total_frames),
        "total_tasks": len(tasks),
        "total_videos": n_episodes * len(video_keys),
        "total_chunks": (n_episodes + chunks_size - 1) // chunks_size,
        "chunks_size": chunks_size,
        "fps": info["fps"],
        "splits": {"train": f"0:{n_episodes}"},
        "data_path": V21_DATA_PATH,
        "video_path": V21_VIDEO_PATH if video_keys else None,
        "features": features,
    }
    (staging / "meta" / "info.json").write_text(json.dumps(v21, indent=4))
    report.files = [f"meta/{name}" for name in ("info.json", "episodes.jsonl", "tasks.jsonl", "episodes_stats.jsonl",
                                                "modality.json", "stats.json")] + report.files
    for rel, text in (extra_files or {}).items():
        (staging / rel).parent.mkdir(parents=True, exist_ok=True)
        (staging / rel).write_text(text)
        report.files.append(rel)
    staging.rename(out)
    return report
