"""A LeRobot checkpoint run in a child process, reached over the GR00T protocol on loopback.

Why: inference in the serving process shares its interpreter lock with the 50 Hz control thread.
A busy machine can deschedule the inference thread while it holds the lock, and the control thread
then waits for the lock however high its own priority (seen once at a load average of 5 on 2 cores:
2 missed deadlines in 60 s in-thread, none in a process; `benchmarks/vla_deadlines.py` runs both). The
child is `omniclone vla-policy-server` on 127.0.0.1 with a random port and a random API token; it is
stopped (kill endpoint, then SIGTERM) when the policy is closed, and stops by itself when the
serving process is gone however it ended (it watches its parent).
"""

from __future__ import annotations

import os
import queue
import secrets
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from omniclone.vla.environment import PARENT_ENV, TOKEN_ENV
from omniclone.vla.groot_client import GR00TRemotePolicy
from omniclone.vla.policy import PolicyError, PolicyObservation

STARTUP_TIMEOUT_S: float = 600.0  # importing torch and LeRobot and loading the weights on a loaded machine
READY_MARK: str = "serving "


class PolicyProcess:
    """`ChunkPolicy` of a checkpoint served by a child `omniclone vla-policy-server`."""

    def __init__(self, path: str | Path, device: str = "cpu", *, threads: int | None = None, timeout_s: float = 15.0,
                 startup_timeout_s: float = STARTUP_TIMEOUT_S) -> None:
        token = secrets.token_hex(16)
        self._stderr = tempfile.TemporaryFile(mode="w+")
        cmd = [sys.executable, "-m", "omniclone.cli", "vla-policy-server", "--policy", str(path), "--listen", "127.0.0.1:0", "--device", device]
        if threads is not None:
            cmd += ["--threads", str(threads)]
        self.process = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self._stderr, text=True,
                                        env={**os.environ, TOKEN_ENV: token, PARENT_ENV: str(os.getpid())})
        lines: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._read_stdout, args=(lines,), daemon=True).start()
        deadline = time.monotonic() + startup_timeout_s
        ready = None
        while ready is None:
            try:
                line = lines.get(timeout=max(0.1, deadline - time.monotonic()))
            except queue.Empty:
                self.close()
                raise PolicyError(f"{path}: the policy process did not start within {startup_timeout_s:g} s") from None
            if line is None:
                self.process.wait(10)
                message = self._failure(path)
                self.close()
                raise PolicyError(message)
            if line.startswith(READY_MARK) and " on zmq://" in line:
                ready = line
        at = ready.rfind(" on zmq://")
        served, url = ready[len(READY_MARK) : at], ready[at + 4 :].split()[0]
        try:
            self.remote = GR00TRemotePolicy(url, api_token=token, timeout_s=timeout_s, check_widths=False)  # our own server: the layout's widths
        except PolicyError:
            self.close()
            raise
        self.description = f"{served} (inference process {self.process.pid})"
        self.action_names = self.remote.action_names
        self.chunk_size = self.remote.chunk_size
        self.observation_offsets = self.remote.observation_offsets
        self.needs_image = self.remote.needs_image

    def _read_stdout(self, lines: queue.Queue) -> None:
        for line in self.process.stdout:
            lines.put(line.strip())
        lines.put(None)

    def _failure(self, path) -> str:
        self._stderr.seek(0)
        tail = [line for line in self._stderr.read().strip().splitlines() if line.strip()]
        reason = tail[-1] if tail else f"exit status {self.process.returncode}"
        return f"{path}: the policy process failed: {reason.removeprefix('omniclone vla-policy-server: error: ')}"

    def predict_chunk(self, observation: PolicyObservation) -> np.ndarray:
        return self.remote.predict_chunk(observation)

    def reset(self) -> None:
        self.remote.reset()

    def close(self) -> None:
        remote = getattr(self, "remote", None)
        if remote is not None:
            try:
                remote.client.kill()
            except PolicyError:
                pass
            remote.close()
            self.remote = None
        if self.process.poll() is None:
            try:
                self.process.wait(5)
            except subprocess.TimeoutExpired:
                self.process.terminate()
                try:
                    self.process.wait(10)
                except subprocess.TimeoutExpired:
                    self.process.kill()
                    self.process.wait()
        self._stderr.close()
