"""`omniclone dataset upload --dry-run` (validation, offline) and `omniclone dataset replay` on a lerobot-record dataset."""

from __future__ import annotations

import json
import shutil
import subprocess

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
    assert main(["dataset", "validate", str(root), "--no-repair"]) == 2
    assert "modality.json: missing" in capsys.readouterr().err
    assert not (root / "meta" / "modality.json").exists()
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    assert main(["dataset", "upload", str(root), "--repo-id", "someone/g1_sim"]) == 2
    assert "HF_HUB_OFFLINE" in capsys.readouterr().err
    assert main(["dataset", "upload", str(root), "--repo-id", "not-a-repo-id", "--dry-run"]) == 2


def test_edit_dataset_output_gets_its_modality_back(recorded, tmp_path, capsys):
    """lerobot-edit-dataset writes no meta/modality.json; validate (and upload) regenerate it from meta/info.json."""
    from tests.collect.conftest import BIN, REPO_ID, offline_env

    edited = tmp_path / "edited"
    result = subprocess.run(
        [str(BIN / "lerobot-edit-dataset"), f"--repo_id={REPO_ID}", f"--root={recorded['root']}", "--new_repo_id=omniclone/edited",
         f"--new_root={edited}", "--operation.type=delete_episodes", "--operation.episode_indices=[0]"],
        env=offline_env(tmp_path), capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert (edited / "meta" / "info.json").is_file() and not (edited / "meta" / "modality.json").exists()
    assert main(["dataset", "validate", str(edited)]) == 0
    out = capsys.readouterr().out
    assert "repaired meta/modality.json: was missing, regenerated" in out and "valid; 1 episode(s)" in out
    assert json.loads((edited / "meta" / "modality.json").read_text()) == json.loads((recorded["root"] / "meta" / "modality.json").read_text())
    (edited / "meta" / "modality.json").unlink()
    assert main(["dataset", "upload", str(edited), "--repo-id", "someone/edited", "--dry-run"]) == 0
    assert "dry run: valid" in capsys.readouterr().out and (edited / "meta" / "modality.json").is_file()


def test_replay_reports_tracking_error(recorded, tmp_path, capsys):
    out_json = tmp_path / "replay.json"
    assert main(["dataset", "replay", str(recorded["root"]), "--episode", "0", "--json", str(out_json)]) == 0
    report = json.loads(out_json.read_text())
    n = json.loads((recorded["root"] / "meta" / "info.json").read_text())
    assert report["frames"] > 0 and report["controller"] in {"default", "replay"}
    assert 0 <= report["joint_rmse_deg"] <= report["joint_rmse_deg_no_lag"] + 1e-9
    assert report["joint_rmse_deg"] < 45 and report["hand_rmse"] < 0.05 and report["head_rmse_deg"] < 5
    assert "joint position RMSE" in capsys.readouterr().out
    assert main(["dataset", "replay", str(recorded["root"]), "--episode", str(n["total_episodes"])]) == 2
