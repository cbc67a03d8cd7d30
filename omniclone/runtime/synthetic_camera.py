"""A synthetic head camera whose frames encode their capture time, to check the 50 Hz synchronisation.

Frame n is `BITS` horizontal grey bands showing the bits of the Gray code of n (band j is 255 where
bit j is set, else 0). Consecutive frames differ in exactly one band, so a blend
(1 - a) F_n + a F_m of two delivered frames is recognisable after lossy video coding: the bands the
two frames share keep their value and the ones that differ take the value 255 a or 255 (1 - a).
`decode_time` fits a for each pair of consecutive delivered frames near an expected instant (least
squares over the band values) and keeps the pair that explains the image: the image stands for the
instant (1 - a) t_n + a t_m. Codes repeat after 2^BITS frames (34 s at 30 Hz).
"""

from __future__ import annotations

import numpy as np

BITS: int = 10
SEARCH_FRAMES: int = 4  # pairs tried on each side of the expected instant
MAX_RESIDUAL: float = 12.0  # grey levels: beyond this, no blend of a frame pair explains the image


def frame_code(index: int) -> np.ndarray:
    """The band values (BITS,) of frame `index`: its Gray code, bit j -> 0 or 255."""
    gray = index ^ (index >> 1)
    return np.array([255.0 * ((gray >> j) & 1) for j in range(BITS)])


def synthetic_frame(index: int, height: int, width: int) -> np.ndarray:
    code = frame_code(index).astype(np.uint8)
    rows = (np.arange(height) * BITS) // height
    return np.broadcast_to(code[rows][:, None, None], (height, width, 3)).copy()


def _bands(image: np.ndarray) -> np.ndarray:
    """The median grey value of each band's interior (away from band edges)."""
    height = image.shape[0]
    values = np.empty(BITS)
    for j in range(BITS):
        top, bottom = (j * height) // BITS, ((j + 1) * height) // BITS
        margin = max(0, (bottom - top) // 4)
        values[j] = np.median(image[top + margin : max(top + margin + 1, bottom - margin)])
    return values


def fit_blend(image: np.ndarray, first: int, second: int | None = None) -> tuple[float, float]:
    """(weight a, residual in grey levels) of `image` as (1 - a) F_first + a F_second (second = first + 1)."""
    pixel = _bands(image)
    a, b = frame_code(first), frame_code(first + 1 if second is None else second)
    d = b - a
    w = float(np.clip(np.dot(pixel - a, d) / np.dot(d, d), 0.0, 1.0))
    return w, float(np.linalg.norm(a + w * d - pixel))


def decode_time(image: np.ndarray, indices: np.ndarray, times: np.ndarray, near: float | None = None) -> float | None:
    """The instant a recorded (possibly lossy) frame stands for, given the frames the camera delivered
    (capture `indices` and `times`, in order): the blend of two consecutive delivered frames that
    explains the image, searched around `near` (everywhere when None); None when none does."""
    if near is None:
        candidates = range(len(times) - 1)
    else:
        centre = int(np.searchsorted(times, near))
        candidates = range(max(0, centre - SEARCH_FRAMES), min(len(times) - 1, centre + SEARCH_FRAMES))
    best = None
    for n in candidates:
        w, residual = fit_blend(image, int(indices[n]), int(indices[n + 1]))
        if best is None or residual < best[0]:
            best = (residual, (1 - w) * times[n] + w * times[n + 1])
    if best is None or best[0] > MAX_RESIDUAL:
        return None
    return float(best[1])
