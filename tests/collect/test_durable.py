"""Crash-safe episodes and storage checks: SIGKILL of lerobot-record mid-episode, a failure mid-save,
resuming afterwards, an unwritable root and a full disk refused before recording starts."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from omniclone.collect.durable import STAGING_DIR, DatasetStorageError, check_storage
from omniclone.collect.layout import ACTION_NAMES, STATE_NAMES
from omniclone.runtime.synthetic_camera import synthetic_frame
from tests.collect.conftest import REPO_ID, record_and_kill


def _features():
    from lerobot.utils.feature_utils import hw_to_dataset_features

    return {
        **hw_to_dataset_features(dict.fromkeys(ACTION_NAMES, float), "action"),
        **hw_to_dataset_features({**dict.fromkeys(STATE_NAMES, float), "head": (48, 64, 3)}, "observation"),
    }


def _add_episode(ds, n, seed):
    rng = np.random.default_rng(seed)
    for i in range(n):
        ds.add_frame({"observation.state": rng.normal(size=47).astype(np.float32), "action": rng.normal(size=47).astype(np.float32),
                      "observation.images.head": synthetic_frame(i, 48, 64), "task": "durability"})
    ds.save_episode()


def _load(root):
    from lerobot.datasets import LeRobotDataset

    return LeRobotDataset("test/durable", root=root, video_backend="pyav")


@pytest.mark.slow
def test_sigkill_mid_episode_leaves_every_earlier_episode_loadable(tmp_path):
    root = tmp_path / "ds"
    saved = record_and_kill(root, tmp_path)
    from lerobot.datasets import LeRobotDataset

    ds = LeRobotDataset(REPO_ID, root=root, video_backend="pyav")
    assert ds.num_episodes >= saved >= 2
    for e in range(ds.num_episodes):
        last = int(ds.meta.episodes[e]["dataset_to_index"]) - 1
        item = ds[last]  # the episode's last frame decodes from its own video file
        assert int(item["episode_index"]) == e and tuple(item["observation.images.head"].shape) == (3, 480, 640)


def test_a_failed_save_keeps_earlier_episodes_and_recording_resumes(tmp_path):
    from lerobot.datasets import LeRobotDataset

    from omniclone.collect import durable

    durable.install()
    root = tmp_path / "ds"
    ds = LeRobotDataset.create("test/durable", 50, _features(), root=root, robot_type="omniclone_g1")
    _add_episode(ds, 20, 0)
    _add_episode(ds, 25, 1)

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    ds.writer._save_episode_video = disk_full  # the third save dies after its data file was written
    with pytest.raises(OSError, match="No space"):
        _add_episode(ds, 30, 2)
    # what a crash at that moment leaves on disk: the two committed episodes, nothing half-visible
    reopened = _load(root)
    assert reopened.num_episodes == 2 and reopened.num_frames == 45
    assert not (root / STAGING_DIR).exists()
    np.testing.assert_array_equal(np.asarray(reopened.hf_dataset["episode_index"]), [0] * 20 + [1] * 25)
    del ds  # the recorder is gone; a new session resumes
    resumed = LeRobotDataset.resume("test/durable", root=root)
    _add_episode(resumed, 10, 3)
    resumed.finalize()
    final = _load(root)
    assert final.num_episodes == 3 and final.num_frames == 55
    assert tuple(final[54]["observation.images.head"].shape) == (3, 48, 64)


def test_unwritable_root_and_full_disk_fail_before_recording(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(DatasetStorageError, match="is not a directory"):
        check_storage(blocker / "ds", 1)
    if os.geteuid() == 0:
        unwritable = Path("/proc/omniclone_ds")  # not even root may create files in /proc
    else:
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        unwritable = locked / "ds"
    with pytest.raises(DatasetStorageError, match="not writable"):
        check_storage(unwritable, 1)
    with pytest.raises(DatasetStorageError, match="MB free"):
        check_storage(tmp_path / "ds", 1e12)
    check_storage(tmp_path / "ds", 1)  # a sane root passes


def test_lerobot_record_refuses_a_full_disk_before_connecting(tmp_path):
    from lerobot.datasets import LeRobotDataset

    from omniclone.collect import OmniCloneG1, OmniCloneG1Config

    OmniCloneG1(OmniCloneG1Config(min_free_disk_mb=10**9, camera="none"))  # what lerobot-record builds first
    try:
        with pytest.raises(DatasetStorageError, match="robot.min_free_disk_mb"):
            LeRobotDataset.create("test/full", 50, _features(), root=tmp_path / "ds", robot_type="omniclone_g1")
        assert not (tmp_path / "ds").exists()
        other = LeRobotDataset.create("test/other", 50, _features(), root=tmp_path / "other", robot_type="so101_follower")
        assert not hasattr(other.writer, "_omniclone_durable")  # other robots' datasets are left alone
    finally:
        from omniclone.collect import durable

        durable.install(min_free_mb=1024)


def test_a_dataset_at_another_fps_than_the_control_rate_is_refused_before_anything_is_written(tmp_path):
    from lerobot.datasets import LeRobotDataset

    from omniclone.collect import durable

    durable.install()
    root = tmp_path / "ds30"
    with pytest.raises(durable.DatasetRateError, match=r"fps must be 50 \(--dataset.fps=50\), got 30"):
        LeRobotDataset.create("test/durable", 30, _features(), root=root, robot_type="omniclone_g1")
    assert not root.exists()
    other = LeRobotDataset.create("test/other", 30, _features(), root=tmp_path / "other", robot_type="so100")  # not ours: untouched
    assert other.fps == 30


def test_episode_field_providers_add_columns_to_each_episode_row(tmp_path):
    from lerobot.datasets import LeRobotDataset

    from omniclone.collect import durable

    durable.install()
    outcomes = iter([{"task_success": True, "task_seed": 3}, {"task_success": False, "task_seed": 4}])
    provider = lambda: next(outcomes)  # noqa: E731
    durable.EPISODE_FIELD_PROVIDERS.append(provider)
    try:
        root = tmp_path / "ds"
        ds = LeRobotDataset.create("test/durable", 50, _features(), root=root, robot_type="omniclone_g1")
        _add_episode(ds, 12, 0)
        _add_episode(ds, 15, 1)
        ds.finalize()
    finally:
        durable.EPISODE_FIELD_PROVIDERS.remove(provider)
    episodes = _load(root).meta.episodes
    assert list(episodes["task_success"]) == [True, False]
    assert list(episodes["task_seed"]) == [3, 4]
    assert list(episodes["length"]) == [12, 15]
    assert "save_episode" not in vars(ds.meta)  # the metadata object is LeRobot's own again after each save
