"""`omniclone task record` through the real teleop path: UDP, receiver, FIFO, omniclone_g1 in the pick_place scene,
LeRobot's record loop. The dataset loads in LeRobot with each episode's task string and success columns."""

import json

import numpy as np
import pytest

from omniclone.embodiment.task_layout import sample_layout
from omniclone.embodiment.timing import POLICY_HZ


@pytest.mark.slow
def test_scripted_episodes_are_recorded_with_their_verdicts(tmp_path):
    from lerobot.datasets import LeRobotDataset

    from omniclone.tasks.record import RecordSettings, record_task

    root = tmp_path / "pick"
    seen = []
    summary = record_task(RecordSettings(task="pick_place", root=root, episodes=2, seed=3, camera="synthetic"),
                          progress=lambda done, total, fields: seen.append((done, total, fields["task_seed"])))
    assert seen == [(1, 2, 3), (2, 2, 4)]
    ds = LeRobotDataset("omniclone/task", root=root, video_backend="pyav")
    assert ds.num_episodes == 2
    episodes = ds.meta.episodes
    assert list(episodes["task_seed"]) == [3, 4] and list(episodes["task_name"]) == ["pick_place"] * 2
    assert [bool(v) for v in episodes["task_success"]] == [f["task_success"] for f in summary["per_episode"]]
    for e in range(2):
        assert list(episodes[e]["tasks"]) == [sample_layout("pick_place", 3 + e).task_string]
        failure = episodes[e]["task_failure"]
        assert (failure == "") == bool(episodes[e]["task_success"])
    # lock-step: every tick of the plan and its settling time is a row, however slowly the loop ran
    from omniclone.tasks.grasp import home_wrists, right_hand_grasp
    from omniclone.tasks.plan import plan_task
    from omniclone.tasks.record import SETTLE_S

    planned = [int(round((plan_task(lay, right_hand_grasp(lay.object_edge), *home_wrists()).duration + SETTLE_S) * POLICY_HZ))
               for lay in (sample_layout("pick_place", 3), sample_layout("pick_place", 4))]
    lengths = [int(n) for n in episodes["length"]]
    assert summary["frames"] == ds.num_frames == sum(lengths)
    # (plus the frames the operator held at its gates, waiting for the robot's hand or the cube, and any re-grasp)
    planned = [p + sum(f["operator_waited_frames"].values()) + f["operator_regrasp_frames"] for p, f in zip(planned, summary["per_episode"])]
    assert lengths == planned
    # each episode starts where its operator's plan starts (the robot's reset), as `run_scripted_episode` does
    from omniclone.tasks.operator import ScriptedOperator

    states = np.asarray(ds.hf_dataset.with_format("numpy")[:]["observation.state"])
    for e, lay in enumerate((sample_layout("pick_place", 3), sample_layout("pick_place", 4))):
        start = ScriptedOperator(plan_task(lay, right_hand_grasp(lay.object_edge), *home_wrists())).frame(0)
        np.testing.assert_allclose(states[sum(lengths[:e]), :29], start.joint_pos, atol=1e-5)
    assert summary["robot"]["falls"] == 0
    # the recorded commands are the operator's: the right hand closes during the grasp and the arm reaches out
    hands = np.asarray(ds.hf_dataset.with_format("numpy")[:]["action"])[:, 29 + 6 : 29 + 12]
    assert hands.max() > 0.9 and hands[:25].max() < 0.01
    saved = json.loads((root / "meta" / "omniclone_task_summary.json").read_text())
    assert saved["episodes"] == 2 and saved["seeds"] == [3, 4]
