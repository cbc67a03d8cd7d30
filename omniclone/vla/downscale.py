"""A recorded LeRobot dataset's camera videos downscaled, for training a vision policy on a CPU (`vla-train`'s
`images.size` writes its training view's videos with it).

ACT's ResNet-18 on the G1's 480x640 head camera costs seconds per training step and ~1.3 s per chunk on a
2-core CPU, longer than a 16-step chunk lasts (0.32 s). Trained on 120x160 frames (the same camera, area-
averaged), both shrink ~16x; `vla-serve` resizes the live camera to the policy's input size the same way.
The recorded dataset is not touched.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from omniclone.sim.video import VideoWriter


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
