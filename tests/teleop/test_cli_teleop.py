"""`omniclone teleop` as a user runs it: serve and send as two processes over loopback, keys, clear errors."""

import json
import re
import signal
import socket
import subprocess
import sys
import time

import pytest

from omniclone.cli import main
from omniclone.motion import save_motion
from omniclone.teleop.latency import DERIVED, STAGES
from tests.helpers import interruptible, swaying_clip

pytestmark = pytest.mark.realtime  # wall-clock timing of a loop: runs alone, after the parallel part


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_and_send_processes_with_a_key(tmp_path):
    motion = save_motion(swaying_clip(seconds=2.0), tmp_path / "sway.npz")
    key = tmp_path / "teleop.key"
    assert main(["teleop", "keygen", "--out", str(key)]) == 0
    assert (key.stat().st_mode & 0o777) == 0o600 and len(key.read_text().strip()) == 64
    port = _free_port()
    log = tmp_path / "serve.jsonl"
    cli = [sys.executable, "-m", "omniclone.cli", "teleop"]
    serve = subprocess.Popen(
        cli + ["serve", "--listen", f"127.0.0.1:{port}", "--log", str(log), "--key-file", str(key), "--quiet", "--controller", "replay"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=interruptible,
    )
    try:
        banner = serve.stdout.readline()
        assert "serving on 127.0.0.1" in banner and "authenticated" in banner
        send = subprocess.run(
            cli + ["send", "--input", str(motion), "--to", f"127.0.0.1:{port}", "--seconds", "1.5", "--key-file", str(key), "--quiet"],
            capture_output=True, text=True, timeout=120,
        )
        assert send.returncode == 0, send.stderr
        sent = int(re.search(r"sent (\d+) frames", send.stdout).group(1))
        assert 60 <= sent <= 75, send.stdout  # 1.5 s at 50 Hz; a starved sender skips the ticks it overran
        time.sleep(1.0)  # past the stale timeout
        serve.send_signal(signal.SIGINT)  # Ctrl-C: the server stops cleanly and writes its report
        out, err = serve.communicate(timeout=120)
    finally:
        serve.kill()
    assert serve.returncode == 0, err
    summary = json.loads(log.with_suffix(".summary.json").read_text())
    assert summary["authentication"] == "required" and summary["controller_errors"] == 0
    assert summary["receiver"]["accepted"] == sent and summary["receiver"]["rejected"] == 0
    assert [c["new"] for c in summary["mode_changes"]] == ["tracking", "safe_hold"]
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert records[0]["type"] == "start" and records[-1]["type"] == "end"
    timed = [r for r in records if r["type"] == "tick" and "us" in r]
    assert len(timed) >= sent - 10 and set(timed[0]["us"]) == set(STAGES + DERIVED)
    assert all(r["us"]["end_to_end"] > r["us"]["buffer"] > 0 for r in timed)


def test_user_errors_are_one_clear_line(tmp_path, capsys):
    assert main(["teleop", "serve", "--listen", "0.0.0.0:9870"]) == 2  # refused before anything is bound
    assert "is not loopback: give a pre-shared key" in capsys.readouterr().err
    assert main(["teleop", "send", "--to", "198.51.100.7:9870", "--input", "x.npz"]) == 2
    assert "is not loopback" in capsys.readouterr().err
    assert main(["teleop", "serve", "--listen", "127.0.0.1:nope"]) == 2
    assert "port 'nope' is not a number" in capsys.readouterr().err
    assert main(["teleop", "serve", "--controller", "nosuch.module:Thing", "--no-log"]) == 2
    assert "policy spec 'nosuch.module:Thing' cannot be loaded" in capsys.readouterr().err
    bad_key = tmp_path / "k"
    bad_key.write_text("abc")
    assert main(["teleop", "send", "--key-file", str(bad_key), "--input", "x.npz"]) == 2
    assert "expected hex digits" in capsys.readouterr().err or "at least 16" in capsys.readouterr().err


def test_bvh_source_with_a_missing_file_is_one_clear_line(tmp_path, capsys):
    assert main(["teleop", "send", "--source", "bvh", "--input", str(tmp_path / "walk.bvh")]) == 2
    err = capsys.readouterr().err
    assert "walk.bvh: file: does not exist" in err
