"""A synthetic head camera whose frames encode their capture time, to check the 50 Hz synchronisation.

Frame n (captured at t_n) is flat colour: red = 255 if n is even else 0, green = 255 - red, blue =
8 (n mod 32). A linear blend of frames n and n+1 with weight a therefore has green/(red+green)
= a (n even) or 1 - a (n odd), and blue = 8 (n + a) while n mod 32 < 31: from a recorded pixel one
reads back n and a, hence the instant (1 - a) t_n + a t_{n+1} that the image represents.
"""

from __future__ import annotations

import numpy as np

BLUE_STEP: int = 8
BLUE_PERIOD: int = 32


def synthetic_frame(index: int, height: int, width: int) -> np.ndarray:
    image = np.empty((height, width, 3), dtype=np.uint8)
    even = index % 2 == 0
    image[..., 0] = 255 if even else 0
    image[..., 1] = 0 if even else 255
    image[..., 2] = BLUE_STEP * (index % BLUE_PERIOD)
    return image


def decode_frame(image: np.ndarray) -> tuple[int, float] | None:
    """(n mod 32, weight) of a recorded (possibly blended, lossy) synthetic frame: it blends n and n+1.

    None where the image is not a synthetic frame or the blend crosses the blue wrap (n mod 32 == 31).
    """
    r, g, b = (float(np.median(image[..., c])) for c in range(3))
    total = r + g
    if total < 128:
        return None
    green_share = g / total
    coarse = b / BLUE_STEP  # n + weight (mod 32), within compression noise
    best = None
    for n_mod in (int(np.floor(coarse)) - 1, int(np.floor(coarse)), int(np.floor(coarse)) + 1):
        if n_mod < 0 or n_mod >= BLUE_PERIOD - 1:
            continue
        weight = green_share if n_mod % 2 == 0 else 1.0 - green_share  # parity decides the split
        err = abs((n_mod + weight) - coarse)
        if best is None or err < best[0]:
            best = (err, n_mod, weight)
    if best is None or best[0] > 0.5:
        return None
    return best[1], best[2]


def decode_time(image: np.ndarray, frame_times: np.ndarray, near: float) -> float | None:
    """The instant a recorded frame stands for: (1 - a) t_n + a t_(n+1), choosing among the capture
    indices with the decoded n mod 32 the one whose instant is nearest `near`."""
    decoded = decode_frame(image)
    if decoded is None:
        return None
    n_mod, weight = decoded
    candidates = np.nonzero(np.arange(len(frame_times) - 1) % BLUE_PERIOD == n_mod)[0]
    if len(candidates) == 0:
        return None
    times = (1 - weight) * frame_times[candidates] + weight * frame_times[candidates + 1]
    return float(times[np.argmin(np.abs(times - near))])
