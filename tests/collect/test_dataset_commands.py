"""`omniclone dataset upload --dry-run` (validation, offline) and `omniclone dataset replay` on a lerobot-record dataset."""

from __future__ import annotations

import json
import shutil

import pytest

from omniclone.cli import main
from omniclone.collect.validate import validate_dataset

pytestmark = pytest.mark.slow


def test_upload_dry_run_validates_and_lists_exactly_the_dataset(recorded, tmp_path, capsys):
    root = tmp_path / "ds"
    shutil.copytree(recorded["root"], root)
    (root / "tmp_leftover").mkdir()  # what a killed recorder's streaming encoder leaves behind
    (root / "tmp_leftover" / "partial.mp4").write_bytes(b"\0" * 100)
    assert main(["dataset", "upload", str(root), "--repo-id", "someone/g1_sim", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "dry run: valid, nothing sent" in out and "meta/modality.json" in out
    report = validate_dataset(root)
    assert report.ok and report.episodes == 2 and "tmp_leftover/partial.mp4" in report.ignored
    assert not any("tmp_leftover" in f for f in report.files)
    assert sum(f.startswith("videos/") for f in report.files) == sum(f.startswith("data/") for f in report.files) == 2


def test_upload_refuses_a_damaged_dataset_and_the_offline_hub(recorded, tmp_path, capsys, monkeypatch):
    root = tmp_path / "ds"
    shutil.copytree(recorded["root"], root)
    video = next((root / "videos").glob("*/*/file-001.mp4"))
    video.write_bytes(video.read_bytes()[: video.stat().st_size // 3])  # truncated
    assert main(["dataset", "upload", str(root), "--repo-id", "someone/g1_sim", "--dry-run"]) == 2
    assert "file-001.mp4" in capsys.readouterr().err
    shutil.rmtree(root)
    shutil.copytree(recorded["root"], root)
    (root / "meta" / "modality.json").unlink()
    assert main(["dataset", "upload", str(root), "--repo-id", "someone/g1_sim", "--dry-run"]) == 2
    assert "modality.json: missing" in capsys.readouterr().err
    shutil.copy(recorded["root"] / "meta" / "modality.json", root / "meta" / "modality.json")
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    assert main(["dataset", "upload", str(root), "--repo-id", "someone/g1_sim"]) == 2
    assert "HF_HUB_OFFLINE" in capsys.readouterr().err
    assert main(["dataset", "upload", str(root), "--repo-id", "not-a-repo-id", "--dry-run"]) == 2


def test_replay_reports_tracking_error(recorded, tmp_path, capsys):
    out_json = tmp_path / "replay.json"
    assert main(["dataset", "replay", str(recorded["root"]), "--episode", "0", "--json", str(out_json)]) == 0
    report = json.loads(out_json.read_text())
    n = json.loads((recorded["root"] / "meta" / "info.json").read_text())
    assert report["frames"] > 0 and report["controller"] in {"tracker", "joint_replay"}
    assert 0 <= report["joint_rmse_deg"] <= report["joint_rmse_deg_no_lag"] + 1e-9
    assert report["joint_rmse_deg"] < 45 and report["hand_rmse"] < 0.05 and report["head_rmse_deg"] < 5
    assert "joint position RMSE" in capsys.readouterr().out
    assert main(["dataset", "replay", str(recorded["root"]), "--episode", str(n["total_episodes"])]) == 2
