"""The `ChunkPolicy` behind a --policy argument: a GR00T server (zmq://HOST:PORT) or a LeRobot checkpoint directory."""

from __future__ import annotations

import os
from pathlib import Path

from omniclone.vla.groot_wires import AUTO


def default_threads() -> int:
    """Torch threads for in-process inference: one less than the cores (the control thread keeps one), at least 1."""
    return max(1, (os.cpu_count() or 2) - 1)


def open_policy(spec: str, *, device: str = "cpu", threads: int | None = None, api_token: str | None = None, timeout_s: float = 15.0,
                inference: str = "thread", wire: str = AUTO):
    """A `ChunkPolicy` for --policy: zmq://HOST:PORT is a GR00T server, anything else a LeRobot checkpoint directory
    (run in this process, or with inference="process" in a child policy server)."""
    if spec.startswith(("zmq://", "tcp://")):
        from omniclone.vla.groot_client import GR00TRemotePolicy

        return GR00TRemotePolicy(spec, api_token=api_token, timeout_s=timeout_s, wire=wire)
    threads = threads if threads is not None else default_threads()
    if inference == "process":
        from omniclone.vla.policy_process import PolicyProcess

        if not (Path(spec).expanduser() / "config.json").is_file():
            from omniclone.vla.policy import PolicyError

            raise PolicyError(f"{spec}: not a LeRobot policy checkpoint (no config.json); expected e.g. outputs/train/.../checkpoints/last/pretrained_model")
        return PolicyProcess(spec, device, threads=threads, timeout_s=timeout_s)
    from omniclone.vla.lerobot_policy import LeRobotChunkPolicy

    return LeRobotChunkPolicy(spec, device, threads=threads)
