"""rerun's web viewer and its data server on loopback, in a child process (rerun's CLI, `--serve-web`).

The SDK's own `serve_grpc`/`serve_web_viewer` listen on every interface; the CLI's `--bind` keeps both
ports on the address given (loopback by default), so nothing beyond this machine sees the robot.
The CLI binary runs in a process group of its own and dies with the process that started it
(`python -m rerun` would wrap it in a second process that a terminate leaves orphaned).
"""

from __future__ import annotations

import ctypes
import os
import signal
import socket
import subprocess
import sys
import time
from urllib.parse import quote

DEFAULT_HOST: str = "127.0.0.1"
DEFAULT_WEB_PORT: int = 9090  # rerun's defaults
DEFAULT_GRPC_PORT: int = 9876


class ViewerError(RuntimeError):
    """The web viewer could not be served (a port in use, rerun missing, the server exited)."""


def grpc_url(host: str, port: int) -> str:
    """The address the SDK logs to and the web viewer reads from."""
    return f"rerun+http://{host}:{port}/proxy"


class WebViewer:
    """`python -m rerun --serve-web` bound to `host`: the web viewer on `web_port`, its data server on `grpc_port`."""

    def __init__(self, host: str = DEFAULT_HOST, web_port: int = DEFAULT_WEB_PORT, grpc_port: int = DEFAULT_GRPC_PORT,
                 *, memory_limit: str = "1GiB", start_timeout_s: float = 30.0) -> None:
        self.host, self.web_port, self.grpc_port = host, web_port, grpc_port
        self.memory_limit = memory_limit
        self.start_timeout_s = start_timeout_s
        self._proc: subprocess.Popen | None = None

    @property
    def data_url(self) -> str:
        return grpc_url(self.host, self.grpc_port)

    @property
    def url(self) -> str:
        """The page to open in a browser: the viewer, connected to this server's data."""
        return f"http://{self.host}:{self.web_port}/?url={quote(self.data_url, safe='')}"

    def start(self) -> str:
        """Start the server and wait until both ports accept connections; returns `url`."""
        for name, port in (("--view-port", self.web_port), ("--view-grpc-port", self.grpc_port)):
            _check_free(self.host, port, name)
        cmd = [rerun_cli(), "--serve-web", "--bind", self.host, "--port", str(self.grpc_port),
               "--web-viewer-port", str(self.web_port), "--server-memory-limit", self.memory_limit, "--hide-welcome-screen"]
        self._proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                      start_new_session=True, preexec_fn=_die_with_parent)
        deadline = time.monotonic() + self.start_timeout_s
        while not (_accepts(self.host, self.web_port) and _accepts(self.host, self.grpc_port)):
            if self._proc.poll() is not None:
                err = (self._proc.stderr.read() or "").strip().splitlines()
                self._proc = None
                raise ViewerError(f"rerun's web viewer exited at start: {err[-1] if err else 'no message'}")
            if time.monotonic() > deadline:
                self.close()
                raise ViewerError(f"rerun's web viewer did not listen on {self.host}:{self.web_port} within {self.start_timeout_s:g} s")
            time.sleep(0.1)
        return self.url

    def close(self) -> None:
        proc, self._proc = self._proc, None
        if proc is None:
            return
        _signal_group(proc, signal.SIGTERM)
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            _signal_group(proc, signal.SIGKILL)
            proc.wait()
        if proc.stderr is not None:
            proc.stderr.close()


def rerun_cli() -> str:
    """The rerun CLI binary shipped in the rerun-sdk wheel (what `python -m rerun` runs)."""
    import rerun_cli as pkg

    path = os.environ.get("RERUN_CLI_PATH") or os.path.join(os.path.dirname(pkg.__file__), "rerun")
    if not os.path.exists(path):
        raise ViewerError(f"rerun's CLI is missing at {path} (reinstall rerun-sdk)")
    return path


def _die_with_parent() -> None:
    """In the child: SIGTERM when the thread that started it exits (Linux prctl PR_SET_PDEATHSIG)."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM, 0, 0, 0)


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass


def _check_free(host: str, port: int, name: str) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError as exc:
            raise ViewerError(f"{name} {port}: cannot listen on {host}:{port} ({exc.strerror}); choose another port") from None


def _accepts(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(0.5)
        return s.connect_ex((host, port)) == 0
