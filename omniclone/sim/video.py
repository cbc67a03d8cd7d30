"""MP4 writing with PyAV (H.264, yuv420p): plays everywhere, encodes fast on a CPU."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import av
import numpy as np


class VideoWriter:
    """Append RGB frames (H, W, 3) uint8 to an mp4 at a fixed rate."""

    def __init__(self, path: str | Path, fps: float, *, crf: int = 23, preset: str = "veryfast") -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fps = fps
        self._container = av.open(str(self.path), mode="w")
        self._stream = None
        self._options = {"crf": str(crf), "preset": preset}
        self.frames = 0

    def write(self, image: np.ndarray) -> None:
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ValueError(f"{self.path}: frames must be (H, W, 3) uint8, got {image.shape} {image.dtype}")
        if self._stream is None:
            height, width = image.shape[:2]
            if height % 2 or width % 2:
                raise ValueError(f"{self.path}: H.264 needs even frame sizes, got {width}x{height}")
            self._stream = self._container.add_stream("libx264", rate=Fraction(self.fps).limit_denominator(1000))
            self._stream.width = width
            self._stream.height = height
            self._stream.pix_fmt = "yuv420p"
            self._stream.options = self._options
        frame = av.VideoFrame.from_ndarray(image, format="rgb24")
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        self.frames += 1

    def close(self) -> None:
        if self._stream is not None:
            for packet in self._stream.encode():
                self._container.mux(packet)
        self._container.close()

    def __enter__(self) -> "VideoWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_video_frames(path: str | Path) -> list[np.ndarray]:
    """All frames of a video as RGB arrays (for tests and reports)."""
    with av.open(str(path)) as container:
        return [frame.to_ndarray(format="rgb24") for frame in container.decode(video=0)]
