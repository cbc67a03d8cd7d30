"""`lerobot-record` with a bad robot or teleop setting fails in one line before the dataset root exists, so the
next, corrected run is not refused with "already exists"; a UDP source waits a stated time for its first frame."""

from __future__ import annotations

import socket
import subprocess

import pytest

from tests.collect.conftest import lerobot_record

pytestmark = pytest.mark.slow


def _taken_port() -> tuple[socket.socket, int]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    return sock, sock.getsockname()[1]


def test_bad_settings_fail_in_one_line_before_the_root_exists(tmp_path):
    held, port = _taken_port()
    free = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    free.bind(("127.0.0.1", 0))
    quiet_port = free.getsockname()[1]
    free.close()
    cases = {
        "backend": (("--robot.backend=nosuch",), "robot.backend='nosuch': expected one of sim, unitree"),
        "checkpoint": (("--robot.checkpoint=missing.onnx",), "robot.checkpoint=missing.onnx: no such file"),
        "camera": (("--robot.camera=fisheye",), "robot.camera='fisheye': expected one of render, synthetic, none"),
        "port in use": (("--teleop.source=udp", f"--teleop.listen=127.0.0.1:{port}"), f"cannot listen on 127.0.0.1:{port}"),
        "no sender": (("--teleop.source=udp", f"--teleop.listen=127.0.0.1:{quiet_port}", "--teleop.first_frame_timeout_s=1"),
                      f"no frame from a sender on 127.0.0.1:{quiet_port} within 1 s"),
        "fps": (("--dataset.fps=30",), "the dataset's fps must be 50 (--dataset.fps=50), got 30"),
    }
    failures = []
    try:
        procs = {}
        for name, (extra, _) in cases.items():
            root = tmp_path / name.replace(" ", "_")
            procs[name] = (root, lerobot_record(root, tmp_path, episodes=1, seconds=1, camera="none", extra=extra, background=True))
        for name, (root, proc) in procs.items():
            _, err = proc.communicate(timeout=600)
            errors = [line for line in err.splitlines() if "error:" in line]
            expected = cases[name][1]
            if proc.returncode == 0 or "Traceback" in err or len(errors) != 1 or expected not in errors[0] or root.exists():
                failures.append(f"{name}: exit {proc.returncode}, root exists {root.exists()}, error lines {errors}, tail {err[-600:]!r}")
    finally:
        held.close()
    assert not failures, "\n".join(failures)
