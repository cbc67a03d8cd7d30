"""`omniclone bench` end to end through the CLI on a one-clip suite, and its user-facing errors."""

import json

from omniclone.cli import main


def test_build_stats_run_report(tmp_path, capsys):
    suite, results = tmp_path / "suite", tmp_path / "results"
    assert main(["bench", "build", "--out", str(suite), "--seed", "1", "--strata", "jump/low", "--clips-per-stratum", "1", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "| Jump Low | root height max (m) | 1 |" in out
    assert main(["bench", "stats", str(suite)]) == 0
    assert main(["bench", "run", "--suite", str(suite), "--policy", "oracle", "--policy", "replay", "--out", str(results), "--workers", "1"]) == 0
    assert (results / "results.md").is_file() and (results / "radar_sr.png").is_file()
    assert main(["bench", "report", str(results)]) == 0
    data = json.loads((results / "results.json").read_text())
    assert set(data["policies"]) == {"oracle", "replay"}


def test_import_reports_where_clips_landed(tmp_path, capsys):
    suite = tmp_path / "suite"
    assert main(["bench", "build", "--out", str(suite), "--strata", "run/slow", "--clips-per-stratum", "1", "--workers", "1"]) == 0
    clip = next(suite.glob("clips/run/slow/*.npz"))
    capsys.readouterr()
    assert main(["bench", "import", str(clip), "--out", str(tmp_path / "imported")]) == 0
    out = capsys.readouterr().out
    assert f"| {clip.name} | 1 |" in out and "1 (S1)" in out


def test_user_errors_are_one_line_exit_2(tmp_path, capsys):
    assert main(["bench", "run", "--suite", str(tmp_path), "--policy", "nonsense", "--out", str(tmp_path / "r")]) == 2
    assert "unknown policy spec 'nonsense'" in capsys.readouterr().err
    assert main(["bench", "stats", str(tmp_path)]) == 2
    assert "no manifest.json" in capsys.readouterr().err
    assert main(["bench", "build", "--out", str(tmp_path / "s"), "--strata", "walk/high"]) == 2
