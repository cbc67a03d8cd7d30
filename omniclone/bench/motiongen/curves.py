"""Smooth 1-D building blocks for reference trajectories: minimum-jerk blends and quintic segments."""

from __future__ import annotations

import numpy as np


def min_jerk(s: np.ndarray) -> np.ndarray:
    """The minimum-jerk blend 0 -> 1 over s in [0, 1] (zero velocity and acceleration at both ends)."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def quintic(t: np.ndarray, t0: float, t1: float, x0: float, x1: float, v0: float = 0.0, v1: float = 0.0) -> np.ndarray:
    """The quintic from (x0, v0) at t0 to (x1, v1) at t1 with zero acceleration at both ends, evaluated at t."""
    T = t1 - t0
    s = np.clip((t - t0) / T, 0.0, 1.0)
    # Hermite basis of degree 5 with zero end accelerations.
    h00 = 1 - 10 * s**3 + 15 * s**4 - 6 * s**5
    h10 = s - 6 * s**3 + 8 * s**4 - 3 * s**5
    h01 = 10 * s**3 - 15 * s**4 + 6 * s**5
    h11 = -4 * s**3 + 7 * s**4 - 3 * s**5
    return h00 * x0 + h10 * T * v0 + h01 * x1 + h11 * T * v1


class Profile:
    """A piecewise 1-D trajectory: quintic segments and ballistic arcs, continuous in position and velocity."""

    def __init__(self, t0: float, x0: float, v0: float = 0.0) -> None:
        self._segments: list[tuple[float, float, callable]] = []
        self.t, self.x, self.v = float(t0), float(x0), float(v0)
        self._start = (self.t, self.x)

    def hold(self, duration: float) -> "Profile":
        return self.to(self.x, duration, 0.0) if abs(self.v) > 0 else self._add(duration, lambda tt, x=self.x: np.full_like(tt, x), self.x, 0.0)

    def to(self, x1: float, duration: float, v1: float = 0.0) -> "Profile":
        """Move to x1 in `duration`, arriving with velocity v1."""
        t0, x0, v0 = self.t, self.x, self.v
        return self._add(duration, lambda tt: quintic(tt, t0, t0 + duration, x0, x1, v0, v1), x1, v1)

    def ballistic(self, duration: float, acceleration: float) -> "Profile":
        """Free flight under a constant acceleration (gravity) from the current position and velocity."""
        t0, x0, v0 = self.t, self.x, self.v
        x1 = x0 + v0 * duration + 0.5 * acceleration * duration**2
        v1 = v0 + acceleration * duration
        return self._add(duration, lambda tt: x0 + v0 * (tt - t0) + 0.5 * acceleration * (tt - t0) ** 2, x1, v1)

    def _add(self, duration: float, fn, x1: float, v1: float) -> "Profile":
        if duration <= 0:
            raise ValueError(f"Profile segment duration must be positive, got {duration}")
        self._segments.append((self.t, self.t + duration, fn))
        self.t += duration
        self.x, self.v = float(x1), float(v1)
        return self

    def __call__(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64)
        out = np.full_like(t, self._start[1])
        for a, b, fn in self._segments:
            mask = (t >= a) & (t <= b)
            if mask.any():
                out[mask] = fn(t[mask])
        out[t > self.t] = self.x + self.v * (t[t > self.t] - self.t) if self._segments else self.x
        return out
