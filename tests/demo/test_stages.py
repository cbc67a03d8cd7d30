"""Each demo stage on tiny settings, for real: the CMU clip retargeted, the record stage's dataset folder rule, the
tracker rollout renders, a one-clip-per-stratum OmniBench (the recorded task episodes: test_end_to_end)."""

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


def test_record_stage_replaces_an_earlier_demo_dataset_and_refuses_anything_else(tmp_path):
    from omniclone.demo.record import RecordingError, _prepare_root

    earlier = tmp_path / "dataset"
    (earlier / "meta").mkdir(parents=True)
    (earlier / "meta" / "info.json").write_text(json.dumps({"robot_type": "omniclone_g1", "fps": 50}))
    _prepare_root(earlier)
    assert not earlier.exists()
    other = tmp_path / "photos"
    other.mkdir()
    (other / "keep.jpg").write_bytes(b"x")
    with pytest.raises(RecordingError, match="not an omniclone_g1 dataset of an earlier demo: choose another --out"):
        _prepare_root(other)
    assert (other / "keep.jpg").is_file()
    _prepare_root(tmp_path / "new")  # a new folder is left for the recorder to create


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
