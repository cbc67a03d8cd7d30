"""Each demo stage on tiny settings, for real: the CMU clip retargeted, one short episode recorded through UDP
teleop into the sim robot, its downscaled training copy, the tracker rollout renders, a one-clip-per-stratum OmniBench."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from omniclone.embodiment.timing import POLICY_HZ


def test_retarget_stage_writes_a_50hz_g1_clip(retargeted, cmu_bvh):
    from omniclone.motion import load_motion

    r = retargeted
    clip = load_motion(r["clip"])
    assert r["skeleton"] == "cmu" and r["human_fps"] == pytest.approx(120.0)
    assert clip.fps == POLICY_HZ and clip.num_frames == r["frames"]
    # the leading T-pose frame calibrates but is left out: 2751 frames at 120 Hz -> 22.9 s at 50 Hz
    assert r["duration_s"] == pytest.approx((r["human_frames"] - 2) / 120.0, abs=0.03)
    assert r["joints_outside_limits"] == 0 and abs(r["lowest_foot_point_cm"]) < 1.0
    assert all(e < 60 for e in r["end_effector_error_mm"].values())  # close to the scaled human's hands and feet


@pytest.fixture(scope="module")
def recorded(retargeted, tmp_path_factory) -> dict:
    from omniclone.demo.record import record_episodes

    root = tmp_path_factory.mktemp("demo_record") / "dataset"
    return record_episodes(Path(retargeted["clip"]), root, episodes=1, seconds=3.0, task="follow the operator")


def test_record_stage_writes_a_50hz_lerobot_dataset_from_the_udp_stream(recorded):
    from lerobot.datasets import LeRobotDataset

    r = recorded
    assert r["episodes"] == 1 and r["fps"] == 50
    # LeRobot's loop paces itself by the wall clock, so a starved CPU records fewer rows in the 3 s (its rate is a
    # benchmark figure); the lock-step sim clock makes every row it does record one consecutive tick with its own frame
    assert 0 < r["frames"] <= 150 and r["episode_frames"] == [r["frames"]]
    assert r["robot"]["sim_clock"] == "lockstep" and r["robot"]["observation_drops"] == 0
    assert r["robot"]["observations"] >= r["frames"]  # the warm-up observation before the episode is not a row
    ds = LeRobotDataset("omniclone/demo", root=r["root"], video_backend="pyav")
    ts = np.asarray(ds.hf_dataset["timestamp"], dtype=float)
    np.testing.assert_allclose(np.diff(ts), 1 / POLICY_HZ, atol=1e-4)  # consecutive 50 Hz ticks
    assert tuple(ds[len(ds) - 1]["observation.images.head"].shape) == (3, 480, 640)
    assert r["features"]["observation.state"]["shape"] == [47] and r["features"]["action"]["shape"] == [47]
    # every command came through the teleop receiver: frames were sent, accepted, and released with their stamps
    assert r["receiver"]["accepted"] == r["frames_sent"] > 0 and r["receiver"]["rejected"] == 0
    lat = r["teleop_latency_ms"]
    # one latency sample per frame released fresh, so at most one per row (a starved sender delivers in bursts, and a
    # loop period that runs long releases the newer of two due frames)
    assert 0.2 * r["frames"] < lat["capture_to_release"]["n"] <= r["frames"]
    assert lat["capture_to_release"]["p50"] > 15  # the 2-frame FIFO's deliberate ~20-40 ms plus transport (and any starvation)
    assert lat["network"]["p50"] < 5
    # the 30 Hz head camera in simulated time: about 3 frames per 5 ticks
    assert r["robot"]["controller"] == "default" and r["robot"]["camera_frames"] >= 0.5 * r["frames"]
    actions = np.stack(ds.hf_dataset["action"])
    assert np.ptp(actions[:, :29], axis=0).max() > 0.1  # the recorded command moves: it is the streamed motion


def test_downscaled_training_copy_keeps_every_frame(recorded, tmp_path):
    from lerobot.datasets import LeRobotDataset

    from omniclone.vla.downscale import downscaled_copy

    small = downscaled_copy(Path(recorded["root"]), tmp_path / "small", (120, 160))
    ds = LeRobotDataset("omniclone/demo", root=small, video_backend="pyav")
    full = LeRobotDataset("omniclone/demo", root=recorded["root"], video_backend="pyav")
    assert ds.num_frames == full.num_frames == recorded["frames"]
    k = len(ds) - 1
    a, b = ds[k]["observation.images.head"], full[k]["observation.images.head"]
    assert tuple(a.shape) == (3, 120, 160)
    # the same picture, area-averaged: its mean colour matches the full frame's
    np.testing.assert_allclose(a.mean(dim=(1, 2)).numpy(), b.mean(dim=(1, 2)).numpy(), atol=0.03)
    assert json.loads((Path(recorded["root"]) / "meta" / "info.json").read_text())["features"]["observation.images.head"]["shape"] == [480, 640, 3]


def test_tracker_rollout_renders_and_times_the_tracker(retargeted, tmp_path):
    from PIL import Image

    from omniclone.demo.stages import tracker_rollout
    from omniclone.sim.video import read_video_frames

    r = tracker_rollout(Path(retargeted["clip"]), tmp_path, seconds=2.0)
    assert r["act_ms"]["n"] == 100 and 0 < r["act_ms"]["p50"] < 50
    frames = read_video_frames(r["video"])
    assert len(frames) == r["video_frames"] == 50 and frames[0].shape == (480, 640, 3)
    assert len(read_video_frames(r["reference_video"])) == 50
    gif = Image.open(r["gif"])
    assert gif.n_frames == 25 and gif.size == (320, 240)
    assert 0 < r["tracked_s"] <= 2.0 and r["mpjpe_global_mm"] > 0
    assert (r["fell_at_s"] is None) == r["success"]


def test_vla_stage_reports_why_it_cannot_run_without_the_bridge(monkeypatch, tmp_path):
    import importlib.util

    from omniclone.demo import vla

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name.startswith("omniclone.vla") else real(name, *a))
    assert "omniclone.vla" in vla.vla_available()
    with pytest.raises(vla.VLAStageError, match="VLA bridge"):
        vla.train_act(tmp_path, tmp_path / "act", steps=1, batch_size=1)


@pytest.mark.slow
def test_bench_stage_scores_both_policies_on_every_stratum(tmp_path):
    from omniclone.bench.strata import STRATA
    from omniclone.demo.stages import bench_stage

    r = bench_stage(tmp_path / "bench", 1, workers=2)
    assert r["clips"] == len(STRATA) == 18
    assert set(r["overall"]) == {"default", "hold"}
    assert all(r["overall"][p]["episodes"] == 18 for p in r["overall"])
    assert r["overall"]["hold"]["sr"] == 0.0  # doing nothing tracks nothing
    assert set(r["strata"]["default"]) == {s.key for s in STRATA}
    table = Path(r["files"]["markdown"]).read_text()
    assert "| default |" in table and "| hold |" in table
    for key in ("radar_sr", "radar_mpjpe", "csv", "json"):
        assert Path(r["files"][key]).stat().st_size > 0
