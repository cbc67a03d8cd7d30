"""Offscreen rendering of one MuJoCo camera in a process of its own.

Why: an OSMesa render (~16 ms at 480x640 on a small CPU) holds the Python GIL for several
milliseconds at a stretch, so a 50 Hz control thread in the same process is held up that long.
The worker process (`python -m omniclone.sim.render_process`) imports only mujoco and numpy. The
parent sends it a pose (qpos) through a pipe and reads the image from a shared memory buffer;
while it waits it holds no GIL.

Protocol: the parent writes one start byte once it has set the worker's scheduling, the worker
answers a ready byte once its GL context exists; then each request is the sequence number (uint64)
and the scene pose (float64: qpos, then the position and size of each movable geom, see
`scene_pose`), each reply the same sequence number and the worker's render seconds (float64) after
the image is in the buffer. One request is in flight at a time. Movable geoms are those the parent
moves in its model between episodes (a task scene's furniture and target marker): the worker's copy
of the model follows them with every pose.
"""

from __future__ import annotations

import argparse
import os
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

_REPLY = struct.Struct("<Qd")
_START, _READY = b"S", b"R"


class RenderProcessError(RuntimeError):
    """The render worker failed to start or died; the message says how."""


def _shared_dir() -> str | None:
    """Where the image buffer lives: tmpfs (/dev/shm) when the system has it, else the temp folder."""
    return "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None


def _read_exact(fd: int, n: int) -> bytes:
    chunks, got = [], 0
    while got < n:
        chunk = os.read(fd, n - got)
        if not chunk:
            raise EOFError
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


class RenderProcess:
    """Renders `camera` of `model` for given poses in a worker process; `render(qpos)` blocks for the image."""

    def __init__(self, model: mujoco.MjModel, camera: str, height: int, width: int,
                 configure=None, start_timeout_s: float = 60.0, movable_geoms=()) -> None:
        """`configure(pid)` is called on the worker before it creates its GL context (e.g. to set its priority);
        `movable_geoms`: ids of geoms whose position and size each pose carries (`scene_pose`)."""
        if height <= 0 or width <= 0:
            raise ValueError(f"render process: height and width must be positive, got {height}x{width}")
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            raise ValueError(f"render process: the model has no camera named {camera!r}")
        self.nq = model.nq
        self.movable_geoms = np.asarray(movable_geoms, dtype=np.int64)
        self.pose_size = pose_size(model, self.movable_geoms)
        self.shape = (height, width, 3)
        self.seq = 0
        self.render_seconds = 0.0  # worker-side seconds of the latest frame
        self._dir = tempfile.TemporaryDirectory(prefix="omniclone-render-", dir=_shared_dir())
        model_path = Path(self._dir.name) / "model.mjb"
        image_path = Path(self._dir.name) / "image.rgb"
        mujoco.mj_saveModel(model, str(model_path), None)
        image_path.write_bytes(bytes(height * width * 3))
        self._image = np.memmap(image_path, dtype=np.uint8, mode="r", shape=self.shape)
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "omniclone.sim.render_process", "--model", str(model_path), "--image", str(image_path),
             "--camera", camera, "--height", str(height), "--width", str(width),
             "--geoms", ",".join(str(int(g)) for g in self.movable_geoms)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=0, env=os.environ.copy(),
        )
        self.pid = self._proc.pid
        try:
            if configure is not None:
                configure(self.pid)
            self._proc.stdin.write(_START)
            self._await_ready(start_timeout_s)
        except BaseException:
            self.close()
            raise

    def _await_ready(self, timeout_s: float) -> None:
        import select

        ready, _, _ = select.select([self._proc.stdout], [], [], timeout_s)
        if not ready:
            raise RenderProcessError(f"render process: worker {self.pid} did not start within {timeout_s:.0f} s")
        if os.read(self._proc.stdout.fileno(), 1) != _READY:
            raise RenderProcessError(f"render process: worker {self.pid} failed to start ({self._exit_status()}); see its error above")

    def _exit_status(self) -> str:
        try:
            code = self._proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            return "still running"
        return f"exit code {code}"

    def render(self, qpos: np.ndarray) -> np.ndarray:
        """The RGB image (H, W, 3) uint8 of the camera at scene pose `qpos` (`scene_pose`; just qpos without
        movable geoms) — a copy the caller owns."""
        qpos = np.ascontiguousarray(qpos, dtype=np.float64)
        if qpos.shape != (self.pose_size,):
            raise ValueError(f"render process: the pose must have shape ({self.pose_size},) (qpos and {len(self.movable_geoms)} movable geoms), got {qpos.shape}")
        self.seq += 1
        try:
            self._proc.stdin.write(struct.pack("<Q", self.seq) + qpos.tobytes())
            seq, seconds = _REPLY.unpack(_read_exact(self._proc.stdout.fileno(), _REPLY.size))
        except (BrokenPipeError, EOFError, OSError) as exc:
            raise RenderProcessError(f"render process: worker {self.pid} died ({self._exit_status()}); see its error above") from exc
        if seq != self.seq:
            raise RenderProcessError(f"render process: worker answered request {seq}, expected {self.seq}")
        self.render_seconds = seconds
        return np.array(self._image)

    def close(self) -> None:
        proc = getattr(self, "_proc", None)
        if proc is not None and proc.poll() is None:
            try:
                proc.stdin.close()  # end of input: the worker exits
                proc.wait(timeout=5.0)
            except (OSError, subprocess.TimeoutExpired):
                proc.kill()
                proc.wait()
        if proc is not None and proc.stdout is not None:
            proc.stdout.close()
        self._image = None
        self._dir.cleanup()

    def __enter__(self) -> "RenderProcess":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def pose_size(model: mujoco.MjModel, movable_geoms) -> int:
    """Length of a scene pose: nq, and 6 (position, size) per movable geom."""
    return int(model.nq + 6 * len(movable_geoms))


def scene_pose(model: mujoco.MjModel, data: mujoco.MjData, movable_geoms) -> np.ndarray:
    """What a render needs of a moment: qpos, then the movable geoms' positions and sizes (a copy)."""
    if len(movable_geoms) == 0:
        return data.qpos.copy()
    return np.concatenate([data.qpos, model.geom_pos[movable_geoms].ravel(), model.geom_size[movable_geoms].ravel()])


def _apply_pose(model: mujoco.MjModel, data: mujoco.MjData, pose: np.ndarray, geoms: np.ndarray) -> None:
    nq, n = model.nq, len(geoms)
    data.qpos[:] = pose[:nq]
    if n:
        model.geom_pos[geoms] = pose[nq : nq + 3 * n].reshape(n, 3)
        model.geom_size[geoms] = pose[nq + 3 * n :].reshape(n, 3)


def _serve(model_path: str, image_path: str, camera: str, height: int, width: int, geoms: np.ndarray) -> int:
    """The worker: wait for the start byte, make the renderer, then render each requested pose into the buffer."""
    stdin, stdout = sys.stdin.fileno(), sys.stdout.fileno()
    if os.read(stdin, 1) != _START:
        return 1
    model = mujoco.MjModel.from_binary_path(model_path)
    data = mujoco.MjData(model)
    image = np.memmap(image_path, dtype=np.uint8, mode="r+", shape=(height, width, 3))
    renderer = mujoco.Renderer(model, height, width)
    request = 8 + 8 * pose_size(model, geoms)
    _write_all(stdout, _READY)
    try:
        while True:
            try:
                message = _read_exact(stdin, request)
            except EOFError:
                return 0
            start = time.perf_counter()
            seq = struct.unpack_from("<Q", message)[0]
            _apply_pose(model, data, np.frombuffer(message, dtype=np.float64, offset=8), geoms)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            mujoco.mj_camlight(model, data)
            renderer.update_scene(data, camera=camera)
            renderer.render(out=image)
            _write_all(stdout, _REPLY.pack(seq, time.perf_counter() - start))
    finally:
        renderer.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="OmniClone render worker (started by RenderProcess; not a user command).")
    parser.add_argument("--model", required=True)
    parser.add_argument("--image", required=True)
    parser.add_argument("--camera", required=True)
    parser.add_argument("--height", type=int, required=True)
    parser.add_argument("--width", type=int, required=True)
    parser.add_argument("--geoms", default="", help="comma-separated ids of the movable geoms")
    args = parser.parse_args(argv)
    geoms = np.array([int(g) for g in args.geoms.split(",") if g], dtype=np.int64)
    return _serve(args.model, args.image, args.camera, args.height, args.width, geoms)


if __name__ == "__main__":
    sys.exit(main())
