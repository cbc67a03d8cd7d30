"""Camera frames on the robot clock, and the image at any 50 Hz tick by temporal interpolation.

Method: the head camera delivers frames at ~30 Hz, each stamped with its capture time on the
robot clock. The image of tick time t is the per-pixel linear blend of the two frames that bracket
it, I(t) = (1 - a) I(t0) + a I(t1) with a = (t - t0) / (t1 - t0), rounded to uint8 (a = 0 or 1
returns the frame itself). Linear blending is exact for the synthetic camera whose pixel values are
linear in time, keeps every tick's image within its two real neighbours (no invented content), and
costs ~0.3 ms per 480x640 frame (OpenCV `addWeighted`). The price is latency: tick t is complete
only once the first frame captured after t has arrived, one camera period (33 ms) plus the
camera's own latency after t.
"""

from __future__ import annotations

import bisect
import threading
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class CameraFrame:
    time: float  # capture time on the robot clock (s)
    image: np.ndarray  # (H, W, 3) uint8 RGB


def blend(a: np.ndarray, b: np.ndarray, weight: float) -> np.ndarray:
    """(1 - weight) a + weight b, rounded to uint8."""
    if weight <= 0.0:
        return a
    if weight >= 1.0:
        return b
    return cv2.addWeighted(a, 1.0 - weight, b, weight, 0.0)


class FrameTimeline:
    """The last `capacity` camera frames, in capture order; thread-safe.

    A camera thread calls `push`; readers call `image_at(t)`, which blocks until a frame at or
    after t exists (or the timeout passes).
    """

    def __init__(self, capacity: int = 16) -> None:
        self.capacity = capacity
        self._times: list[float] = []
        self._images: list[np.ndarray] = []
        self._cond = threading.Condition()
        self.pushed = 0
        self.out_of_order = 0
        self._closed = False

    def push(self, frame: CameraFrame) -> None:
        with self._cond:
            if self._times and frame.time <= self._times[-1]:
                self.out_of_order += 1  # a frame must be newer than the last one; drop it
                return
            self._times.append(frame.time)
            self._images.append(frame.image)
            if len(self._times) > self.capacity:
                del self._times[0], self._images[0]
            self.pushed += 1
            self._cond.notify_all()

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    @property
    def latest_time(self) -> float | None:
        with self._cond:
            return self._times[-1] if self._times else None

    def latest(self) -> CameraFrame | None:
        with self._cond:
            return CameraFrame(self._times[-1], self._images[-1]) if self._times else None

    def bracket(self, t: float) -> tuple[CameraFrame, CameraFrame, float] | None:
        """(frame before, frame after, weight) for time t, or None when no frame at or after t exists yet.

        Times before the oldest kept frame get the oldest frame (weight 0).
        """
        with self._cond:
            return self._bracket_locked(t)

    def _bracket_locked(self, t: float):
        if not self._times or self._times[-1] < t:
            return None
        i = bisect.bisect_left(self._times, t)
        if i == 0:
            f = CameraFrame(self._times[0], self._images[0])
            return f, f, 0.0
        if self._times[i] == t:
            f = CameraFrame(self._times[i], self._images[i])
            return f, f, 0.0
        t0, t1 = self._times[i - 1], self._times[i]
        return CameraFrame(t0, self._images[i - 1]), CameraFrame(t1, self._images[i]), (t - t0) / (t1 - t0)

    def image_at(self, t: float, timeout: float | None = None) -> np.ndarray | None:
        """The interpolated image at time t; waits up to `timeout` s for the frame after t. None on timeout."""
        with self._cond:
            found = self._cond.wait_for(lambda: self._closed or self._bracket_locked(t) is not None, timeout)
            if not found or self._closed:
                return None
            a, b, w = self._bracket_locked(t)
        return blend(a.image, b.image, w)
