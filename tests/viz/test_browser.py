"""`omniclone teleop serve --view` in a real browser: headless Chromium opens the served viewer and its
screenshot shows the robot (orange) and the reference (blue) in the 3-D view — checked, not just taken.

The screenshot stays in outputs/tests/teleop_live_view.png (docs/teleop.md)."""

from __future__ import annotations

import io
import json
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from omniclone.motion import save_motion
from omniclone.teleop.latency import DERIVED, STAGES
from tests.helpers import interruptible, swaying_clip
from tests.viz.chromium import find_chromium, screenshot_when
from tests.viz.rrd import rows, series

pytestmark = pytest.mark.slow  # Chromium renders rerun's viewer in software: 30-60 s on two busy cores

SCREENSHOT = Path(__file__).resolve().parents[2] / "outputs" / "tests" / "teleop_live_view.png"
MIN_PIXELS = 300  # of each body colour inside the 3-D view: the two skeletons, not an icon or a legend dot


def _free_port(kind=socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def view_area(png: bytes) -> np.ndarray:
    """The 3-D view of the live view's layout (left 3/5 of the page, below the top bar and above the time panel), RGB."""
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int32)
    h, w = rgb.shape[:2]
    return rgb[int(0.1 * h) : int(0.9 * h), : int(0.58 * w)]


def body_pixels(area: np.ndarray) -> tuple[int, int]:
    """Pixels of the robot's orange (255, 120, 0) and of the reference's blue (40, 140, 255), shaded."""
    r, g, b = area[..., 0], area[..., 1], area[..., 2]
    orange = (r > 170) & (g > 50) & (g < 180) & (b < 90)
    blue = (b > 170) & (r < 120) & (g > 70)
    return int(orange.sum()), int(blue.sum())


def shows_both_bodies(png: bytes) -> bool:
    orange, blue = body_pixels(view_area(png))
    return orange >= MIN_PIXELS and blue >= MIN_PIXELS


def test_headless_chromium_shows_the_served_live_view_with_data(tmp_path):
    chromium = find_chromium()
    if chromium is None:
        pytest.skip("chromium is not installed: `scripts/bootstrap.sh --extra test` installs Debian's chromium as root "
                    "(otherwise: sudo apt-get install chromium)")
    web, grpc, udp = _free_port(), _free_port(), _free_port(socket.SOCK_DGRAM)
    motion = save_motion(swaying_clip(seconds=3.0), tmp_path / "sway.npz")
    rrd, log = tmp_path / "view.rrd", tmp_path / "serve.jsonl"
    cli = [sys.executable, "-m", "omniclone.cli", "teleop"]
    serve = subprocess.Popen(
        cli + ["serve", "--listen", f"127.0.0.1:{udp}", "--controller", "replay", "--quiet", "--log", str(log), "--view",
               "--view-port", str(web), "--view-grpc-port", str(grpc), "--view-save", str(rrd)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=interruptible)
    send = None
    try:
        lines = [serve.stdout.readline() for _ in range(3)]
        url = next((m.group(1) for line in lines if (m := re.match(r"live view: (\S+)", line))), None)
        assert url == f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy", lines
        assert any(line.startswith("serving on 127.0.0.1") for line in lines), lines
        send = subprocess.Popen(cli + ["send", "--input", str(motion), "--to", f"127.0.0.1:{udp}", "--loop", "--seconds", "90", "--quiet"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        png, seconds = screenshot_when(url, tmp_path / "live_view.png", shows_both_bodies, timeout_s=100.0, chromium=chromium)
    finally:
        if send is not None:
            send.kill()
            send.wait()
        serve.send_signal(signal.SIGINT)
        try:
            serve.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            serve.kill()
    SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(tmp_path / "live_view.png", SCREENSHOT)
    area = view_area(png)
    orange, blue = body_pixels(area)
    # not blank: the 3-D view has both skeletons, shading and the grid (many colours, real contrast)
    assert orange >= MIN_PIXELS and blue >= MIN_PIXELS, (orange, blue, f"see {SCREENSHOT}")
    assert area.std() > 10 and len(np.unique(area.reshape(-1, 3), axis=0)) > 500, f"see {SCREENSHOT}"
    assert seconds < 100.0
    assert serve.returncode == 0
    # what the browser showed is what the server logged: one latency row per frame that reached its PD target
    records = [json.loads(line) for line in log.read_text().splitlines()]
    timed = [r for r in records if r["type"] == "tick" and "us" in r]
    ticks = [r for r in records if r["type"] == "tick"]
    got = rows(rrd)
    assert len(timed) > 100 and got["/latency"] == len(timed)
    assert got["/tracking_error"] == len(ticks)
    idx, latency = series(rrd, "/latency")
    assert list(latency) == list(STAGES + DERIVED)
    np.testing.assert_array_equal(idx, [r["k"] for r in timed])
    for stage in ("network", "buffer", "end_to_end"):  # ms; the log rounds to 0.1 us
        np.testing.assert_allclose(latency[stage], [r["us"][stage] / 1e3 for r in timed], atol=1e-4)
    assert got["/world/robot/bodies"] >= 20  # 3-D poses at up to 15 Hz
