"""Stage 2: scripted `pick_place` episodes recorded through the real teleop path (`omniclone task record`'s job),
with the head camera rendered; and the cut of one episode's head-camera video that the report shows.

    operator thread: ScriptedOperator -> Sender --UDP--> OmniCloneTeleop(source=udp): receiver, FIFO
        -> omniclone_g1 (scene=pick_place, lock-step sim); LeRobot's record_loop writes the episodes
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Callable

from omniclone.demo.config import TASK

REPO_ID = "omniclone/demo"
HEAD_VIDEO_KEY = "observation.images.head"


class RecordingError(RuntimeError):
    """The demo's dataset folder cannot be used, or the recorded dataset is not what the report needs."""


def _prepare_root(root: Path) -> None:
    """The dataset folder must be new; an earlier demo dataset there (and only that) is replaced."""
    if not root.exists():
        return
    info = root / "meta" / "info.json"
    if info.is_file() and json.loads(info.read_text()).get("robot_type") == "omniclone_g1":
        shutil.rmtree(root)
        return
    raise RecordingError(f"{root} exists and is not an omniclone_g1 dataset of an earlier demo: choose another --out")


def record_task_episodes(root: Path, *, episodes: int, progress: Callable[[int, int], None] | None = None) -> dict:
    """Record `episodes` scripted episodes of the demo's task (layout seeds 0..) into `root`; the figures the report uses."""
    from omniclone.tasks.record import RecordSettings, record_task

    root = Path(root)
    _prepare_root(root)
    summary = record_task(RecordSettings(task=TASK, root=root, episodes=episodes, camera="render", repo_id=REPO_ID),
                          progress=None if progress is None else (lambda done, total, _fields: progress(done, total)))
    info = json.loads((root / "meta" / "info.json").read_text())
    return {
        "task": TASK,
        "root": str(root),
        "episodes": summary["episodes"],
        "frames": summary["frames"],
        "fps": float(info["fps"]),
        "episode_frames": _episode_column(root, "length"),
        "task_strings": _episode_column(root, "tasks"),
        "features": {k: {"dtype": v["dtype"], "shape": list(v["shape"])} for k, v in info["features"].items()},
        "successes": summary["successes"],
        "success_rate": summary["success_rate"],
        "failures": summary["failures"],
        "per_episode": summary["per_episode"],
        "robot": summary["robot"],
        "wall_s": summary["wall_s"],
    }


def _episode_column(root: Path, column: str) -> list:
    """One column of meta/episodes, in episode order (`length`: rows; `tasks`: the episode's task strings)."""
    import pyarrow.parquet as pq

    tables = [pq.read_table(p, columns=["episode_index", column]) for p in sorted((root / "meta" / "episodes").rglob("*.parquet"))]
    rows = sorted((int(e), v) for t in tables for e, v in zip(t.column("episode_index").to_pylist(), t.column(column).to_pylist()))
    return [v for _, v in rows]


def episode_video(root: Path, episode: int, dst: Path, *, every: int = 2, key: str = HEAD_VIDEO_KEY) -> dict:
    """Episode `episode`'s frames of the dataset's `key` video (a v3 file holds several) written to `dst`, every `every`-th."""
    import av

    from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata

    from omniclone.sim.video import VideoWriter

    meta = LeRobotDatasetMetadata(REPO_ID, root=root)
    row = meta.episodes[episode]
    start, end = float(row[f"videos/{key}/from_timestamp"]), float(row[f"videos/{key}/to_timestamp"])
    src = Path(root) / meta.get_video_file_path(episode, key)
    half_frame = 0.5 / meta.fps
    kept = 0
    with av.open(str(src)) as container, VideoWriter(dst, meta.fps / every) as writer:
        for frame in container.decode(video=0):
            if frame.time < start - half_frame:
                continue
            if frame.time >= end - half_frame:
                break
            if kept % every == 0:
                writer.write(frame.to_ndarray(format="rgb24"))
            kept += 1
        written = writer.frames
    if written == 0:
        raise RecordingError(f"{src}: no frames of episode {episode} between {start:.2f} and {end:.2f} s")
    return {"video": str(dst), "episode": episode, "source": str(src), "frames": written, "fps": meta.fps / every,
            "seconds": kept / meta.fps}
