"""LeRobot's own tools on omniclone_g1, offline: lerobot-record, LeRobotDataset, lerobot-replay, lerobot-train."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from omniclone.collect.layout import ACTION_NAMES, STATE_NAMES, modality
from tests.collect.conftest import BIN, EPISODES, FPS, REPO_ID, SECONDS, offline_env

pytestmark = pytest.mark.slow


def test_lerobot_record_writes_a_loadable_50hz_dataset(recorded):
    from lerobot.datasets import LeRobotDataset

    ds = LeRobotDataset(REPO_ID, root=recorded["root"], video_backend="pyav")
    assert ds.num_episodes == EPISODES and ds.meta.robot_type == "omniclone_g1" and ds.fps == FPS
    assert ds.features["observation.state"]["names"] == list(STATE_NAMES)
    assert ds.features["action"]["names"] == list(ACTION_NAMES)
    assert tuple(ds.features["observation.state"]["shape"]) == tuple(ds.features["action"]["shape"]) == (47,)
    assert tuple(ds.features["observation.images.head"]["shape"]) == (480, 640, 3)
    ts = np.asarray(ds.hf_dataset["timestamp"], dtype=np.float64)
    ep = np.asarray(ds.hf_dataset["episode_index"])
    for e in range(EPISODES):
        n = int(ds.meta.episodes[e]["length"])
        # LeRobot's loop takes one frame per iteration; on a loaded 2-core machine it may run below 50 Hz
        assert 0.4 * SECONDS * FPS <= n <= SECONDS * FPS + 2, n
        np.testing.assert_allclose(ts[ep == e], np.arange(n) / FPS, atol=1e-6)  # exactly 1/50 s apart
    item = ds[int(ds.num_frames) - 1]
    assert tuple(item["observation.images.head"].shape) == (3, 480, 640)
    assert item["observation.state"].shape == item["action"].shape == (47,)
    state = np.asarray(ds.hf_dataset["observation.state"])
    np.testing.assert_allclose(np.linalg.norm(state[:, 41:45], axis=1), 1.0, atol=1e-5)  # waist quaternion
    # each sample the robot returned was the next 50 Hz tick: no tick dropped inside an episode
    assert recorded["stats"]["observation_drops"] == 0, recorded["stats"]
    assert recorded["stats"]["errors"] == 0
    meta = recorded["root"] / "meta"
    assert json.loads((meta / "modality.json").read_text()) == modality()
    # crash-safe layout: one data / video / episode-index file per episode
    assert len(list((recorded["root"] / "data").glob("*/*.parquet"))) == EPISODES
    assert len(list((recorded["root"] / "videos").glob("*/*/*.mp4"))) == EPISODES


def test_lerobot_replay_replays_an_episode(recorded, tmp_path):
    stats = tmp_path / "replay_stats.json"
    cmd = [str(BIN / "lerobot-replay"), "--robot.type=omniclone_g1", f"--robot.stats_path={stats}", "--robot.camera=none",
           f"--dataset.repo_id={REPO_ID}", f"--dataset.root={recorded['root']}", "--dataset.episode=0", "--play_sounds=false"]
    result = subprocess.run(cmd, env=offline_env(recorded["home"]), capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    from lerobot.datasets import LeRobotDataset

    n = int(LeRobotDataset(REPO_ID, root=recorded["root"]).meta.episodes[0]["length"])
    s = json.loads(stats.read_text())
    assert s["commands_received"] == n and s["errors"] == 0
    assert s["ticks"] >= n  # the robot's own 50 Hz loop ran throughout


def test_lerobot_train_act_three_steps_offline(recorded, tmp_path):
    cmd = [str(BIN / "lerobot-train"), f"--dataset.repo_id={REPO_ID}", f"--dataset.root={recorded['root']}",
           "--dataset.video_backend=pyav", "--policy.type=act", "--policy.pretrained_backbone_weights=null",
           "--policy.device=cpu", "--policy.push_to_hub=false", "--steps=3", "--batch_size=2", "--num_workers=0",
           f"--output_dir={tmp_path / 'train'}", "--save_checkpoint=false", "--wandb.enable=false", "--log_freq=1"]
    result = subprocess.run(cmd, env=offline_env(recorded["home"]), capture_output=True, text=True, timeout=600)
    log = result.stdout + result.stderr
    assert result.returncode == 0, log[-3000:]
    losses = [float(line.split("loss:")[1].split()[0]) for line in log.splitlines() if " step:" in line and "loss:" in line]
    assert len(losses) == 3 and all(np.isfinite(losses)), log[-2000:]
    assert "End of training" in log
