"""Every `omniclone` sub-command, given bad arguments, says what is wrong in one line and exits 2, never with a traceback."""

import argparse
import re
import subprocess
import sys

import pytest

from omniclone.cli import build_parser, main
from omniclone.motion import save_motion
from tests.helpers import swaying_clip

# (sub-command, arguments); GOOD is a valid motion file, TMP the test's folder
BAD = [
    ("motion info", "missing.npz"),
    ("motion info", "GOOD --source-fps -1"),
    ("motion convert", "GOOD out.npz --fps -5"),
    ("motion convert", "GOOD out.npz --fps 0"),
    ("motion convert", "GOOD /nonexistent/dir/out.npz"),
    ("motion convert", "GOOD /"),
    ("motion render", "GOOD out.mp4 --fps 0"),
    ("motion render", "GOOD /nonexistent/out.mp4"),
    ("motion render", "GOOD out.mp4 --start 99"),
    ("bench build", "--out b --clips-per-stratum 0"),
    ("bench build", "--out b --workers 0"),
    ("bench build", "--out b --strata nosuch"),
    ("bench import", "missing.npz --out b"),
    ("bench stats", "missing"),
    ("bench run", "--suite missing --policy nosuch --out r"),
    ("bench report", "missing"),
    ("data recipe", "missing.yaml"),
    ("dataset upload", "missing --repo-id user/name"),
    ("dataset upload", "TMP --repo-id nouser"),
    ("dataset replay", "missing --episode 0"),
    ("dataset replay", "TMP --episode 0"),
    ("dataset validate", "missing"),
    ("dataset validate", "TMP"),
    ("dataset export", "missing OUT --format groot"),
    ("dataset export", "TMP OUT --format groot --chunk 0"),
    ("demo", "--episodes 0"),
    ("demo", "--bvh missing.bvh"),
    ("demo", "--eval-trials 0"),
    ("retarget", "missing.bvh --out x.npz"),
    ("retarget", "GOOD --out x.npz --fps 0"),
    ("sim-bridge", "--command-timeout 0"),
    ("sim-bridge", "--start-pose nosuch"),
    ("sim-bridge", "--interface nosuchif0"),
    ("teleop serve", "--controller-arg policy=missing.onnx --no-log"),
    ("teleop serve", "--buffer 0 --no-log"),
    ("teleop serve", "--listen 127.0.0.1:nope --no-log"),
    ("teleop serve", "--scene kitchen --no-log"),
    ("task record", "pick_place --root TMP"),
    ("task record", "pick_place --root new --episodes 0"),
    ("task record", "stack --root new"),
    ("task eval", "pick_place --policy missing"),
    ("task eval", "pick_place --policy missing --trials 0"),
    ("teleop send", "--input missing.npz"),
    ("teleop send", "--rate 0 --input GOOD"),
    ("teleop relay", "--loss 2"),
    ("teleop relay", "--listen nohost.invalid:1"),
    ("teleop keygen", "--out /nonexistent/teleop.key"),
    ("train-tracker", "--recipe missing.yaml"),
    ("train-tracker", "--recipe GOOD --stage nosuch"),
    ("train-tracker", "--recipe GOOD --backend mujoco --teacher twist2:missing.onnx"),
    ("vla-serve", "--policy missing"),
    ("vla-serve", "--policy missing --chunk 0"),
    ("vla-train", "--recipe missing.yaml --dataset missing -- --steps=1"),
    ("vla-policy-server", "--policy missing"),
    ("vla-policy-server", "--policy missing --listen nohost.invalid:1"),
]


def _leaf_commands(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()) -> set[str]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return set().union(*(_leaf_commands(sub, prefix + (name,)) for name, sub in action.choices.items()))
    return {" ".join(prefix)}


def test_every_sub_command_is_covered():
    assert _leaf_commands(build_parser()) == {command for command, _ in BAD}


def _shown(stderr: str) -> list[str]:
    """The lines a terminal ends up showing (a progress bar redraws its line with carriage returns)."""
    return [line.split("\r")[-1] for line in stderr.splitlines() if line.split("\r")[-1].strip()]


def _check(argv, returncode, err, failures):
    shown = _shown(err)
    errors = [line for line in shown if re.match(r"^omniclone[\w -]*: error: ", line)]
    if returncode != 2 or "Traceback" in err or len(errors) != 1 or shown[-1] != errors[0]:
        failures.append(f"{' '.join(argv)}: exit {returncode}, stderr {shown[-4:]}")


def _cases(tmp_path):
    good = str(save_motion(swaying_clip(seconds=0.5), tmp_path / "good.npz"))
    return [c.split() + [good if a == "GOOD" else str(tmp_path) if a == "TMP" else a for a in args.split()] for c, args in BAD]


@pytest.mark.timeout(1200)
def test_bad_arguments_give_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    """Every case in this process (what `python -m omniclone.cli` runs): exit 2, one error line, no exception."""
    monkeypatch.chdir(tmp_path)
    failures = []
    for argv in _cases(tmp_path):
        try:
            returncode = main(argv)
        except SystemExit as exc:  # argparse's usage errors
            returncode = exc.code
        except BaseException as exc:  # noqa: BLE001 - what would have been a traceback
            returncode = f"{type(exc).__name__}: {exc}"
        _check(argv, returncode, capsys.readouterr().err, failures)
    assert not failures, "\n".join(failures)
    assert not (tmp_path / "b").exists() and not (tmp_path / "r").exists()  # nothing was created on the way


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_the_issue_cases_as_processes(tmp_path):
    """The cases that printed tracebacks or did nothing, as a user runs them."""
    cases = [argv for argv in _cases(tmp_path) if " ".join(argv[:2]) in {"motion convert", "dataset replay"} or "policy=missing.onnx" in argv]
    failures = []
    for argv in cases:
        proc = subprocess.run([sys.executable, "-m", "omniclone.cli", *argv], cwd=tmp_path, capture_output=True, text=True, timeout=900)
        _check(argv, proc.returncode, proc.stderr, failures)
    assert not failures, "\n".join(failures)
