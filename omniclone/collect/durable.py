"""Crash-safe recording of `omniclone_g1` datasets with LeRobot's own writer (lerobot 0.6.1, v3.0 format).

LeRobot's writer keeps one parquet file open across episodes (its footer is written only by
`finalize()`), buffers the episode index in memory, and appends later videos to earlier files;
a recorder killed with SIGKILL therefore loses every episode of the session. For datasets whose
`robot_type` is `omniclone_g1` this module makes each `save_episode` atomic instead:

- every episode gets its own data, video and episode-index files (`data/chunk-000/file-NNN.parquet`,
  ...: a valid v3.0 layout; `meta/info.json` says `data_files_size_in_mb = video_files_size_in_mb = 1`,
  and while recording the limits are 0 in memory), so a committed episode's files are never opened
  for writing again;
- while an episode is saved, its data file, its episode-index row, and the new `info.json`,
  `stats.json` and `tasks.parquet` are written into `.omniclone-staging/` and then moved into place
  with `os.replace` (after `fsync`), `info.json` last: until that last rename the dataset on disk
  is exactly the previous one, and LeRobot reads nothing that a half-written file could spoil.

So a kill at any moment — mid-episode or mid-save — leaves every earlier episode loadable by
`LeRobotDataset`. It also checks the storage before recording starts (root writable, enough free
space, fps equal to the 50 Hz control rate) and writes `meta/modality.json` (GR00T layout). `install()` hooks `LeRobotDataset.create` and
`LeRobotDataset.resume`. The record entry points install it, never the robot: `lerobot-record` through the
`lerobot_robot_omniclone` plugin, which LeRobot's CLIs import before they parse their arguments; `omniclone demo`
and the benchmarks call `install()` themselves, and so must a script of yours that records `omniclone_g1` with
LeRobot's `record_loop` (the robot warns at connect when it is not installed: its episode resets ride on it).
Datasets of other robots are not touched.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import logging
import os
import shutil
import tempfile
import types
from pathlib import Path
from typing import Any

import datasets
import pyarrow.parquet as pq
from lerobot.datasets import dataset_metadata as _lr_meta
from lerobot.datasets import dataset_writer as _lr_writer
from lerobot.datasets.feature_utils import get_hf_features_from_features
from lerobot.datasets.io_utils import embed_images
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.datasets.utils import DEFAULT_TASKS_PATH, INFO_PATH, STATS_PATH, DatasetInfo, update_chunk_file_indices
from lerobot.utils.constants import HF_LEROBOT_HOME

from omniclone.collect.config_omniclone_g1 import ROBOT_TYPE
from omniclone.collect.errors import RecordingConfigError, RecordingError
from omniclone.collect.layout import modality
from omniclone.embodiment.timing import POLICY_HZ
from omniclone.runtime.rate import current_scheduling, restore_scheduling

logger = logging.getLogger(__name__)

# The LeRobot internals this module relies on, written for lerobot 0.6.1: attributes of `DatasetWriter` and
# `LeRobotDatasetMetadata`, and the module-level metadata writers it stages. tests/collect/test_lerobot_internals.py
# fails, naming the attribute and LeRobot's version, when one of them is gone.
LEROBOT_VERSION = "0.6.1"
WRITER_INTERNALS: tuple[str, ...] = ("_meta", "_root", "_latest_episode", "_recorded_frames", "_batch_encoding_size",
                                     "_rgb_encoder", "save_episode", "clear_episode_buffer", "_save_episode_data")
METADATA_INTERNALS: tuple[str, ...] = ("save_episode", "_flush_metadata_buffer", "_pq_writer", "_metadata_buffer", "_metadata_buffer_size", "root",
                                       "info", "episodes", "chunks_size", "data_path", "image_keys", "video_keys", "features",
                                       "total_episodes", "robot_type")
METADATA_WRITERS: tuple[tuple[Any, str, str], ...] = (
    (_lr_meta, "write_info", INFO_PATH),
    (_lr_meta, "write_stats", STATS_PATH),
    (_lr_meta, "write_tasks", DEFAULT_TASKS_PATH),
    (_lr_writer, "write_info", INFO_PATH),
)

STAGING_DIR = ".omniclone-staging"
MODALITY_PATH = "meta/modality.json"
_NEVER_FLUSH = 1 << 30
ON_DISK_FILE_SIZE_MB = 1  # what info.json records for the per-episode file limits (LeRobot requires > 0)


class DatasetStorageError(RecordingError):
    """The dataset root cannot take a recording (not writable, not enough free space)."""


class DatasetRateError(RecordingConfigError):
    """The dataset's fps is not the robot's control rate: its rows would carry wrong timestamps."""


def check_rate(fps: float, where: str) -> None:
    """An `omniclone_g1` dataset has one row per 50 Hz control tick, so its fps must be 50."""
    if fps != POLICY_HZ:
        raise DatasetRateError(
            f"{where}: omniclone_g1 records one row per control tick at {POLICY_HZ:g} Hz, so the dataset's fps must be "
            f"{POLICY_HZ:g} (--dataset.fps={POLICY_HZ:g}), got {fps}; rows at another fps would be stamped with the wrong times"
        )


class DurabilityError(RecordingError):
    """The dataset settings would make episodes non-atomic."""


# -- storage checks -----------------------------------------------------------------------------------


def check_storage(root: str | Path, min_free_mb: float) -> None:
    """Fail now, with one clear line, if a recording into `root` cannot succeed."""
    root = Path(root).expanduser().absolute()
    probe = root
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise DatasetStorageError(f"cannot record into {root}: {probe} is not a directory")
    try:
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as exc:
        raise DatasetStorageError(f"cannot record into {root}: {probe} is not writable ({exc.strerror or exc})") from None
    free_mb = shutil.disk_usage(probe).free / 2**20
    if free_mb < min_free_mb:
        raise DatasetStorageError(
            f"cannot record into {root}: only {free_mb:.0f} MB free on its file system, at least {min_free_mb:.0f} MB "
            "needed (robot.min_free_disk_mb)"
        )


# -- atomic files ---------------------------------------------------------------------------------------


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_json_atomic(path: Path, value: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(value, indent=4) + "\n")
    _fsync(tmp)
    os.replace(tmp, path)


def write_modality(root: str | Path, video_keys=None) -> Path:
    """`meta/modality.json` (GR00T LeRobot layout) for an `omniclone_g1` dataset with these video features."""
    path = Path(root) / MODALITY_PATH
    write_json_atomic(path, modality(video_keys))
    return path


class _Stage:
    """Files of one episode being saved: written under root/.omniclone-staging, committed by rename."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.dir = root / STAGING_DIR
        shutil.rmtree(self.dir, ignore_errors=True)
        self.dir.mkdir(parents=True)
        self.files: list[str] = []

    def add(self, relpath: str) -> Path:
        if relpath not in self.files:
            self.files.append(relpath)
        path = self.dir / relpath
        path.parent.mkdir(parents=True, exist_ok=True)
        return path

    def commit(self) -> None:
        def order(rel: str) -> int:  # data, then the episode index, then metadata; info.json last
            return 0 if rel.startswith("data/") else 1 if rel.startswith("meta/episodes/") else 3 if rel == INFO_PATH else 2

        for rel in self.files:
            _fsync(self.dir / rel)
        for rel in sorted(self.files, key=order):
            target = self.root / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(self.dir / rel, target)
        _fsync(self.root / "meta")
        self.discard()

    def discard(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)


_ACTIVE: dict[Path, _Stage] = {}  # dataset root -> the stage of the episode being saved
_DURABLE: set[Path] = set()  # roots of datasets made durable in this process


def _info_on_disk(info: DatasetInfo) -> DatasetInfo:
    """The info to write: the in-memory file limits of 0 (a new file every episode) recorded as 1 MB."""
    return dataclasses.replace(info, data_files_size_in_mb=ON_DISK_FILE_SIZE_MB, video_files_size_in_mb=ON_DISK_FILE_SIZE_MB)


def _staged(write, relpath: str):
    """Wrap one of LeRobot's metadata writers so that, during a durable save, it writes into the stage."""

    def wrapper(obj, local_dir):
        root = Path(local_dir).absolute()
        if root in _DURABLE and isinstance(obj, DatasetInfo):
            obj = _info_on_disk(obj)
        stage = _ACTIVE.get(root)
        if stage is None:
            return write(obj, local_dir)
        stage.add(relpath)
        return write(obj, stage.dir)

    wrapper.__wrapped__ = write
    wrapper._omniclone_staged = True
    return wrapper


def _hook_metadata_writers() -> None:
    for module, name, rel in METADATA_WRITERS:
        current = getattr(module, name)
        if not getattr(current, "_omniclone_staged", False):
            setattr(module, name, _staged(current, rel))


# -- the durable writer -----------------------------------------------------------------------------------


def _save_episode_data(writer, episode_buffer: dict) -> dict:
    """Replaces `DatasetWriter._save_episode_data`: the episode's rows into their own staged parquet file."""
    meta = writer._meta
    stage = _ACTIVE[Path(writer._root).absolute()]
    hf_features = get_hf_features_from_features(meta.features)
    ep_dict = {key: episode_buffer[key] for key in hf_features}
    dataset = datasets.Dataset.from_dict(ep_dict, features=hf_features, split="train")
    if meta.image_keys:
        # Only `image` features carry bytes to embed. The per-row map costs ~80 ms under the GIL per episode,
        # which the 50 Hz control thread would wait through: skipped for video and numeric features.
        dataset = embed_images(dataset)
    table = dataset.with_format("arrow")[:]
    previous = writer._latest_episode
    if previous is None and meta.episodes is not None and len(meta.episodes) > 0:
        previous = meta.episodes[-1]
    if previous is None:
        chunk, file = 0, 0
    else:
        chunk, file = update_chunk_file_indices(int(previous["data/chunk_index"]), int(previous["data/file_index"]), meta.chunks_size)
    start = int(episode_buffer["index"][0])
    relpath = meta.data_path.format(chunk_index=chunk, file_index=file)
    pq.write_table(table, stage.add(relpath), compression="snappy", use_dictionary=True)
    metadata = {
        "data/chunk_index": chunk,
        "data/file_index": file,
        "dataset_from_index": start,
        "dataset_to_index": start + len(table),
    }
    writer._latest_episode = {**ep_dict, **metadata}
    writer._recorded_frames += len(table)
    return metadata


def _save_episode(writer, original, episode_data: dict | None = None, parallel_encoding: bool = True) -> None:
    """Replaces `DatasetWriter.save_episode`: LeRobot's save with every file staged, then one commit."""
    meta = writer._meta
    root = Path(writer._root).absolute()
    stage = _Stage(root)
    _ACTIVE[root] = stage
    episode = meta.total_episodes
    scheduling = current_scheduling()
    fields = episode_fields()
    try:
        if fields:
            meta_save = meta.save_episode  # this call's row gets the fields: LeRobot keeps extra columns of meta/episodes
            meta.save_episode = lambda index, length, tasks, stats, metadata: meta_save(index, length, tasks, stats, {**metadata, **fields})
        try:
            original(episode_data, parallel_encoding)
        finally:
            if fields:
                del meta.save_episode
        saved_root = meta.root
        meta.root = stage.dir  # the buffered episode-index row goes into the stage too
        try:
            meta._flush_metadata_buffer()
            if meta._pq_writer is not None:
                stage.add(str(Path(meta._pq_writer.where).relative_to(stage.dir)))
                meta._pq_writer.close()
                meta._pq_writer = None
        finally:
            meta.root = saved_root
    except BaseException:
        meta._metadata_buffer.clear()  # never let finalize() write the failed episode's index row
        stage.discard()
        logger.error("episode %d was not saved; the %d episode(s) before it are intact", episode, episode)
        raise
    finally:
        _ACTIVE.pop(root, None)
        restore_scheduling(scheduling)  # SVT-AV1 run as root leaves the encoding thread at SCHED_FIFO 99
    stage.commit()
    _episode_boundary()


# Called after every saved or discarded (re-recorded) episode of an omniclone_g1 dataset: the next
# frame added belongs to a new episode. OmniCloneG1 resets the simulated robot there (episode_reset).
EPISODE_LISTENERS: list = []

# Called as each episode is saved, before the reset: each returns columns for the episode's row of
# meta/episodes (OmniCloneG1 in a task scene: the task's success and its reasons, the layout seed).
EPISODE_FIELD_PROVIDERS: list = []


def episode_fields() -> dict[str, Any]:
    """The episode-row columns every provider gives now (a failing provider is logged and gives none)."""
    out: dict[str, Any] = {}
    for provider in list(EPISODE_FIELD_PROVIDERS):
        try:
            out.update(provider())
        except Exception:  # noqa: BLE001 - a provider never spoils a saved episode
            logger.exception("omniclone_g1: episode-field provider %r failed", provider)
    return out


def _episode_boundary() -> None:
    for listener in list(EPISODE_LISTENERS):
        try:
            listener()
        except Exception:  # noqa: BLE001 - a listener never spoils a saved episode
            logger.exception("omniclone_g1: episode-boundary listener %r failed", listener)


def _clear_episode_buffer(writer, original, *args, **kwargs):
    original(*args, **kwargs)
    _episode_boundary()


def _warn_realtime_encoder(vcodec: str) -> None:
    """SVT-AV1 (LeRobot's default codec) run as root puts its ~40 encoder threads and the thread that
    encodes under SCHED_FIFO 99, above the robot's 50 Hz control thread: say so, and what to use instead."""
    if "svtav1" in str(vcodec) and hasattr(os, "geteuid") and os.geteuid() == 0:
        logger.warning(
            "omniclone_g1: recording as root with vcodec=%s: SVT-AV1 runs its encoder threads at real-time priority 99, "
            "above the control thread, which then misses deadlines while video encodes. Record with "
            "--dataset.rgb_encoder.vcodec=h264 --dataset.streaming_encoding=true (measured in docs/benchmarks.md), "
            "or not as root.", vcodec)


def make_durable(dataset: LeRobotDataset) -> LeRobotDataset:
    """Make every later `dataset.save_episode()` atomic (see the module docstring)."""
    writer, meta = dataset.writer, dataset.meta
    if writer is None:
        raise DurabilityError("make_durable needs a dataset opened for writing (LeRobotDataset.create or .resume)")
    if getattr(writer, "_omniclone_durable", False):
        return dataset
    if writer._batch_encoding_size > 1:
        raise DurabilityError(
            f"video_encoding_batch_size={writer._batch_encoding_size} leaves saved episodes without their videos until a "
            "later batch: episodes would not be atomic. Use --dataset.video_encoding_batch_size=1 "
            "(and --dataset.streaming_encoding=true for instant saves)"
        )
    _warn_realtime_encoder(writer._rgb_encoder.vcodec)
    _hook_metadata_writers()
    root = Path(dataset.root)
    shutil.rmtree(root / STAGING_DIR, ignore_errors=True)  # left by a recorder killed mid-save
    meta.info.data_files_size_in_mb = 0  # one data / video / episode-index file per episode
    meta.info.video_files_size_in_mb = 0
    meta._metadata_buffer_size = _NEVER_FLUSH  # the episode index is flushed by _save_episode, staged
    _DURABLE.add(root.absolute())
    write_json_atomic(root / INFO_PATH, _info_on_disk(meta.info).to_dict())
    if not (root / MODALITY_PATH).is_file():
        write_modality(root, meta.video_keys)
    original = writer.save_episode
    writer.save_episode = types.MethodType(lambda self, *a, **k: _save_episode(self, original, *a, **k), writer)
    original_clear = writer.clear_episode_buffer
    writer.clear_episode_buffer = types.MethodType(lambda self, *a, **k: _clear_episode_buffer(self, original_clear, *a, **k), writer)
    writer._save_episode_data = types.MethodType(_save_episode_data, writer)
    writer._omniclone_durable = True
    return dataset


# -- hooks into LeRobotDataset ------------------------------------------------------------------------------

_settings = {"min_free_mb": 1024.0}


def set_min_free_mb(min_free_mb: float) -> None:
    """The free space an `omniclone_g1` dataset's file system must have when it is created (robot.min_free_disk_mb)."""
    _settings["min_free_mb"] = float(min_free_mb)


def installed() -> bool:
    return bool(getattr(LeRobotDataset.create, "_omniclone", False))


def install(min_free_mb: float | None = None) -> None:
    """Hook `LeRobotDataset.create/resume`: `omniclone_g1` datasets get storage checks and atomic episodes."""
    if min_free_mb is not None:
        set_min_free_mb(min_free_mb)
    if installed():
        return
    original_create = LeRobotDataset.create.__func__
    original_resume = LeRobotDataset.resume.__func__
    create_sig = inspect.signature(original_create)
    resume_sig = inspect.signature(original_resume)

    def create(cls, *args, **kwargs):
        bound = create_sig.bind(cls, *args, **kwargs).arguments
        ours = bound.get("robot_type") == ROBOT_TYPE
        if ours:
            root = bound.get("root") or HF_LEROBOT_HOME / bound["repo_id"]
            check_rate(bound["fps"], f"dataset {root}")
            check_storage(root, _settings["min_free_mb"])
            if Path(root).exists():
                raise DatasetStorageError(f"cannot record into {root}: it already exists (choose a new root, or resume)")
        dataset = original_create(cls, *args, **kwargs)
        return make_durable(dataset) if ours else dataset

    def resume(cls, *args, **kwargs):
        bound = resume_sig.bind(cls, *args, **kwargs).arguments
        if bound.get("root"):
            info = Path(bound["root"]) / INFO_PATH
            on_disk = json.loads(info.read_text()) if info.is_file() else {}
            if on_disk.get("robot_type") == ROBOT_TYPE:
                check_rate(on_disk.get("fps"), f"dataset {bound['root']} (meta/info.json field fps)")
                check_storage(bound["root"], _settings["min_free_mb"])
        dataset = original_resume(cls, *args, **kwargs)
        return make_durable(dataset) if dataset.meta.robot_type == ROBOT_TYPE else dataset

    create._omniclone = True
    resume._omniclone = True
    create.__wrapped__, resume.__wrapped__ = original_create, original_resume  # their signatures stay LeRobot's
    LeRobotDataset.create = classmethod(create)
    LeRobotDataset.resume = classmethod(resume)
