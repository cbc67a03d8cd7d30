"""A copy of a recorded LeRobot dataset whose camera videos are downscaled, for training a vision policy on a CPU.

ACT's ResNet-18 on the G1's 480x640 head camera costs seconds per training step and ~1.3 s per chunk on a
2-core CPU, longer than a 16-step chunk lasts (0.32 s). Trained on 120x160 frames (the same camera, area-
averaged), both shrink ~16x; `vla-serve` resizes the live camera to the policy's input size the same way.
Everything but the videos and the image feature shapes is copied unchanged; the recorded dataset is not touched.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from omniclone.sim.video import VideoWriter


def parse_size(text: str) -> tuple[int, int] | None:
    """'HxW' -> (H, W); 'native' -> None (train on the recorded frames as they are)."""
    if text.strip().lower() == "native":
        return None
    try:
        h, w = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"expected HEIGHTxWIDTH (e.g. 120x160) or 'native', got {text!r}") from None
    if h <= 0 or w <= 0 or h % 2 or w % 2:
        raise ValueError(f"image size {text!r}: height and width must be positive and even (H.264)")
    return h, w


def downscaled_copy(root: Path, dst: Path, size: tuple[int, int]) -> Path:
    """Copy the dataset at `root` to `dst` with every video frame resized to `size` (H, W); returns `dst`."""
    root, dst = Path(root), Path(dst)
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(root, dst, ignore=shutil.ignore_patterns("videos", ".omniclone-staging"))
    info_path = dst / "meta" / "info.json"
    info = downscale_videos(root, dst, json.loads(info_path.read_text()), size)
    info_path.write_text(json.dumps(info, indent=4))
    return dst


def downscale_videos(root: Path, dst: Path, info: dict, size: tuple[int, int]) -> dict:
    """Write every video of the dataset at `root` under `dst/videos`, its frames resized to `size` (H, W, area
    averaging); returns `info` (the dataset's info.json) with the video features' shapes changed to match."""
    import av
    import cv2

    h, w = size
    for key, feature in info["features"].items():
        if feature.get("dtype") != "video":
            continue
        feature["shape"] = [h, w, feature["shape"][2]]
        feature.setdefault("info", {}).update({"video.height": h, "video.width": w})
        for src in sorted((Path(root) / "videos" / key).rglob("*.mp4")):
            out = Path(dst) / src.relative_to(root)
            with av.open(str(src)) as container:
                stream = container.streams.video[0]
                fps = float(stream.average_rate)
                with VideoWriter(out, fps, crf=18) as writer:
                    for frame in container.decode(stream):
                        image = cv2.resize(frame.to_ndarray(format="rgb24"), (w, h), interpolation=cv2.INTER_AREA)
                        writer.write(np.ascontiguousarray(image))
    return info
