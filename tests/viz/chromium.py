"""Headless Chromium driven over the DevTools protocol: load a page, screenshot it until a check passes."""

from __future__ import annotations

import base64
import json
import shutil
import subprocess
import tempfile
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path

CHROMIUM_CANDIDATES: tuple[str, ...] = ("/usr/bin/chromium", "chromium", "chromium-browser", "google-chrome")
# /work/.library/env/machines/python.md: what works on a closed network; rerun's viewer needs WebGL/WebGPU,
# which SwiftShader (a software rasterizer) gives a GPU-less headless Chromium.
FLAGS: tuple[str, ...] = (
    "--headless", "--no-sandbox", "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
)


def find_chromium() -> str | None:
    for c in CHROMIUM_CANDIDATES:
        path = shutil.which(c)
        if path:
            return path
    return None


def screenshot_when(url: str, out: Path, ready: Callable[[bytes], bool], *, timeout_s: float = 90.0, every_s: float = 2.0,
                    size: tuple[int, int] = (1280, 800), chromium: str | None = None) -> tuple[bytes, float]:
    """Open `url`, screenshot (PNG) every `every_s` until `ready(png)` or `timeout_s`; the last one is written to `out`.

    Returns (png, seconds from launch to the accepted screenshot, or inf if none was)."""
    from websockets.sync.client import connect

    exe = chromium or find_chromium()
    if exe is None:
        raise FileNotFoundError("chromium is not installed")
    profile = tempfile.mkdtemp(prefix="omniclone-chromium-")
    proc = subprocess.Popen([exe, *FLAGS, f"--user-data-dir={profile}", f"--window-size={size[0]},{size[1]}", "--remote-debugging-port=0",
                             "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.monotonic()
    try:
        port_file = Path(profile) / "DevToolsActivePort"
        while not port_file.is_file() or not port_file.read_text().strip():
            if proc.poll() is not None or time.monotonic() - t0 > 30:
                raise RuntimeError(f"chromium did not start (exit code {proc.poll()})")
            time.sleep(0.05)
        port = int(port_file.read_text().split()[0])
        pages = [t for t in json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json", timeout=10)) if t["type"] == "page"]
        with connect(pages[0]["webSocketDebuggerUrl"], max_size=None, open_timeout=10) as ws:
            counter = iter(range(1, 1 << 30))

            def call(method: str, **params) -> dict:
                n = next(counter)
                ws.send(json.dumps({"id": n, "method": method, "params": params}))
                while True:
                    msg = json.loads(ws.recv(timeout=60))
                    if msg.get("id") == n:
                        if "error" in msg:
                            raise RuntimeError(f"DevTools {method}: {msg['error']}")
                        return msg["result"]

            call("Page.enable")
            call("Page.navigate", url=url)
            png, accepted = b"", float("inf")
            while time.monotonic() - t0 < timeout_s:
                time.sleep(every_s)
                png = base64.b64decode(call("Page.captureScreenshot", format="png")["data"])
                if ready(png):
                    accepted = time.monotonic() - t0
                    break
            out.write_bytes(png)
            return png, accepted
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        shutil.rmtree(profile, ignore_errors=True)
