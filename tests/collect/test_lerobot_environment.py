"""LeRobot's own tools in this environment: torchcodec loads (no traceback, lerobot-info runs),
lerobot-dataset-viz has rerun, and `lerobot-record --resume=true` (deepdiff) works through the CLI
after the recorder was killed with SIGKILL mid-episode."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.collect.conftest import BIN, REPO_ID, lerobot_record, offline_env, record_and_kill

TORCHCODEC_TRACEBACK = "Could not load libtorchcodec"


def test_torchcodec_loads_and_lerobot_info_runs(tmp_path):
    info = subprocess.run([str(BIN / "lerobot-info")], env=offline_env(tmp_path), capture_output=True, text=True, timeout=300)
    out = info.stdout + info.stderr
    assert info.returncode == 0 and "Traceback" not in out, out[-2000:]
    assert "Torchcodec version: 0." in out  # loaded, not "N/A"
    probe = subprocess.run([sys.executable, "-c", "import torchcodec.decoders; from lerobot.datasets import video_utils"],
                           env=offline_env(tmp_path), capture_output=True, text=True, timeout=300)
    assert probe.returncode == 0 and TORCHCODEC_TRACEBACK not in probe.stderr and "Traceback" not in probe.stderr, probe.stderr[-2000:]


@pytest.mark.slow
def test_dataset_viz_saves_a_rerun_recording(recorded, tmp_path):
    result = subprocess.run(
        [str(BIN / "lerobot-dataset-viz"), f"--repo-id={REPO_ID}", f"--root={recorded['root']}", "--episode-index=0",
         "--save=1", f"--output-dir={tmp_path}", "--num-workers=0"],
        env=offline_env(tmp_path), capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert TORCHCODEC_TRACEBACK not in result.stderr and "Traceback" not in result.stderr
    saved = list(tmp_path.glob("*.rrd"))
    assert saved and saved[0].stat().st_size > 10_000  # the episode's frames, logged for rerun's viewer


@pytest.mark.slow
def test_resume_through_the_cli_after_kill_9(tmp_path):
    from lerobot.datasets import LeRobotDataset

    root = tmp_path / "ds"
    saved = record_and_kill(root, tmp_path)
    resumed = lerobot_record(root, tmp_path, episodes=2, seconds=2, camera="synthetic", extra=("--resume=true",))
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "deepdiff" not in resumed.stderr and TORCHCODEC_TRACEBACK not in resumed.stderr
    ds = LeRobotDataset(REPO_ID, root=root)
    assert ds.num_episodes == saved + 2
    for e in range(ds.num_episodes):  # every earlier finished episode and the new ones load, to their last frame
        last = int(ds.meta.episodes[e]["dataset_to_index"]) - 1
        item = ds[last]
        assert int(item["episode_index"]) == e and item["observation.images.head"].shape[0] == 3
