"""A few minutes of PPO on one standing clip learn something, measured against the untrained policy.

32 envs, 25 iterations (19 200 env steps), no domain randomisation, the MLP variant of the
teacher (on 2 CPU cores it shows learning within minutes; the transformer needs longer, see
docs/tracker.md). Measured twice: the training reward of the last iterations against the
first, and closed-loop tracking in G1Sim (root-relative MPJPE and time kept up) of the trained
policy against a freshly initialised one.
"""

import json

import pytest

pytest.importorskip("mjlab")
torch = pytest.importorskip("torch")

from omniclone.controller.export import export_policy_onnx, policy_metadata  # noqa: E402
from omniclone.controller.observations import teacher_layout  # noqa: E402
from omniclone.controller.tracker import TrackerController  # noqa: E402
from omniclone.bench.episode import track_clip  # noqa: E402
from omniclone.train.evaluate import build_policy_model  # noqa: E402
from omniclone.train.launch import TrainTrackerOptions, train_tracker  # noqa: E402
from tests.train.conftest import standing_clip  # noqa: E402


@pytest.mark.slow
def test_ppo_on_a_standing_clip_beats_the_untrained_policy(stand_file, tmp_path):
    run = train_tracker(TrainTrackerOptions(str(stand_file), num_envs=32, iterations=25, architecture="mlp", randomize=False,
                                            save_interval=1000, log_root=str(tmp_path)))
    records = [json.loads(line) for line in (run / "progress.jsonl").read_text().splitlines()]
    early = sum(r["mean_reward"] for r in records[1:3]) / 2  # iteration 0 has hardly any finished episode
    late = sum(r["mean_reward"] for r in records[-3:]) / 3
    print(f"training reward: iterations 1-2 {early:.2f}, last 3 {late:.2f}; episode length {records[1]['mean_episode_length']:.0f} -> {records[-1]['mean_episode_length']:.0f}")
    assert late > early + 0.5

    torch.manual_seed(0)
    untrained = export_policy_onnx(build_policy_model("teacher", "mlp"), tmp_path / "untrained.onnx", policy_metadata(teacher_layout(), "mlp"))
    clip = standing_clip()
    before = track_clip(TrackerController(untrained), clip)
    after = track_clip(TrackerController(run / "teacher.onnx"), clip)
    print(f"G1Sim untrained: {before}\nG1Sim trained:   {after}")
    assert after.mpjpe_root_mm < before.mpjpe_root_mm - 10.0 or after.frames_tracked > before.frames_tracked + 25  # 0.5 s
