"""The `omniclone` command as a user runs it: help, motion info/convert/render, clear errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from omniclone.cli import main
from omniclone.motion import load_motion, save_motion
from omniclone.sim.video import read_video_frames
from tests.helpers import swaying_clip


def test_help_lists_sub_commands(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for command in ("demo", "motion"):
        assert command in out


def test_console_script_runs():
    result = subprocess.run([sys.executable, "-m", "omniclone.cli", "motion", "--help"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0
    assert "convert" in result.stdout and "render" in result.stdout


def test_motion_info_json(tmp_path, capsys):
    path = save_motion(swaying_clip(seconds=2.0, fps=50.0, speed=0.5), tmp_path / "m.npz")
    assert main(["motion", "info", str(path), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["frames"] == 101
    assert stats["root_speed_mean"] == pytest.approx(0.5, abs=0.05)


def test_motion_convert_resamples(tmp_path, capsys):
    src = save_motion(swaying_clip(seconds=2.0, fps=30.0), tmp_path / "m.csv")
    out = tmp_path / "m.mjlab.npz"
    assert main(["motion", "convert", str(src), str(out), "--fps", "50"]) == 0
    assert "101 frames at 50 fps" in capsys.readouterr().out
    clip = load_motion(out)
    assert clip.fps == 50 and clip.num_frames == 101


def test_motion_render_writes_video(tmp_path):
    src = save_motion(swaying_clip(seconds=1.0), tmp_path / "m.npz")
    out = tmp_path / "m.mp4"
    assert main(["motion", "render", str(src), str(out), "--fps", "10", "--width", "160", "--height", "120"]) == 0
    frames = read_video_frames(out)
    assert len(frames) == 11 and frames[0].shape == (120, 160, 3)
    assert np.std(frames[5]) > 5


def test_bad_input_is_one_clear_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2,3\n")
    assert main(["motion", "info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv: row 1: 3 columns (expected 36" in err
    assert main(["motion", "render", str(save_motion(swaying_clip(), tmp_path / "m.npz")), str(tmp_path / "o.mp4"), "--start", "99"]) == 2
    assert "--start 99.0 is outside the clip" in capsys.readouterr().err
