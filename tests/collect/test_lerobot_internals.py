"""The LeRobot internals `collect/durable.py` relies on (written for lerobot 0.6.1) are still there: each missing one
fails with its name and the installed LeRobot version, before a recording would lose its crash safety."""

from __future__ import annotations

import importlib.metadata
import inspect

import numpy as np

from omniclone.collect import durable

LEROBOT = f"lerobot {importlib.metadata.version('lerobot')} (durable.py was written for {durable.LEROBOT_VERSION})"


def _plain_dataset(root):
    """A dataset of another robot (durable leaves it alone), one numeric feature: LeRobot's writer as it comes."""
    from lerobot.datasets import LeRobotDataset

    features = {"observation.state": {"dtype": "float32", "shape": (2,), "names": ["a", "b"]}}
    return LeRobotDataset.create("test/internals", 50, features, root=root, robot_type="another_robot")


def test_the_writer_and_metadata_attributes_durable_uses_exist(tmp_path):
    ds = _plain_dataset(tmp_path / "ds")
    ds.add_frame({"observation.state": np.zeros(2, dtype=np.float32), "task": "t"})
    ds.save_episode()  # the state after a save, as durable meets it for the next episode
    missing = [f"DatasetWriter.{a}" for a in durable.WRITER_INTERNALS if not hasattr(ds.writer, a)]
    missing += [f"LeRobotDatasetMetadata.{a}" for a in durable.METADATA_INTERNALS if not hasattr(ds.meta, a)]
    missing += [f"{m.__name__}.{name}" for m, name, _ in durable.METADATA_WRITERS if not callable(getattr(m, name, None))]
    assert not missing, f"{LEROBOT}: {', '.join(missing)} gone; omniclone/collect/durable.py must follow LeRobot's writer"
    assert hasattr(ds.meta._pq_writer, "where") or ds.meta._pq_writer is None, f"{LEROBOT}: the episode-index writer has no .where"
    assert hasattr(ds.writer._rgb_encoder, "vcodec"), f"{LEROBOT}: DatasetWriter._rgb_encoder.vcodec gone"
    for name in ("data_files_size_in_mb", "video_files_size_in_mb"):
        assert hasattr(ds.meta.info, name), f"{LEROBOT}: DatasetInfo.{name} gone (durable writes one file per episode with it)"


def test_the_calls_durable_replaces_keep_their_shape():
    from lerobot.datasets.dataset_writer import DatasetWriter
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    save = inspect.signature(DatasetWriter.save_episode).parameters
    assert list(save)[1:3] == ["episode_data", "parallel_encoding"], f"{LEROBOT}: DatasetWriter.save_episode{tuple(save)}"
    assert list(inspect.signature(DatasetWriter._save_episode_data).parameters)[1:] == ["episode_buffer"], (
        f"{LEROBOT}: DatasetWriter._save_episode_data's parameters changed")
    assert "_save_episode_data" in inspect.getsource(DatasetWriter.save_episode), (
        f"{LEROBOT}: DatasetWriter.save_episode no longer calls _save_episode_data, where durable stages the episode's rows")
    for method, params in ((LeRobotDataset.create, ("repo_id", "fps", "root", "robot_type")), (LeRobotDataset.resume, ("repo_id", "root"))):
        have = inspect.signature(method).parameters  # durable.install keeps them (__wrapped__)
        gone = [p for p in params if p not in have]
        assert not gone, f"{LEROBOT}: LeRobotDataset.{method.__name__} lost parameter(s) {gone} that durable.install reads"
