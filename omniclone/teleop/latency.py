"""Latency accounting per stage, from the mocap capture to the PD target, and the loop's timing.

Stages of one frame (each the time between two stamps of `FrameStamps`):
  retarget  capture -> retargeted        (sender: the retargeter; 0 for motion files)
  send      retargeted -> sent           (sender: queued until encoded)
  network   sent -> arrival              (encode, sign, the socket and wire, up to the kernel's receive stamp)
  receive   arrival -> buffered          (socket queue, decode, validate, authenticate, fill, queue)
  buffer    buffered -> released         (the FIFO's deliberate delay plus the wait for the next tick)
  policy    released -> policy           (supervisor's reference window, controller.act returned)
  pd_target policy -> pd_target          (the target limits: the PD targets are ready for the back-end; its write, a DDS send
                                         or the simulator's physics step, is the kernel's own `write` stage)
Derived: overhead = receive + policy + pd_target (a frame's arrival to its PD target, FIFO excluded);
end_to_end = capture -> pd_target. Sender stamps are exact when sender and receiver share a machine.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from omniclone.runtime.frame_buffer import FrameStamps

STAGES: tuple[str, ...] = ("retarget", "send", "network", "receive", "buffer", "policy", "pd_target")
DERIVED: tuple[str, ...] = ("overhead", "end_to_end")
_EDGES = {
    "retarget": ("capture", "retargeted"),
    "send": ("retargeted", "sent"),
    "network": ("sent", "arrival"),
    "receive": ("arrival", "buffered"),
    "buffer": ("buffered", "released"),
    "policy": ("released", "policy"),
    "pd_target": ("policy", "pd_target"),
}


def stage_durations_ns(s: FrameStamps) -> dict[str, int]:
    """Every stage and derived figure of one frame that reached its PD target, in ns."""
    out = {name: getattr(s, b) - getattr(s, a) for name, (a, b) in _EDGES.items()}
    out["overhead"] = out["receive"] + out["policy"] + out["pd_target"]
    out["end_to_end"] = s.pd_target - s.capture
    return out


def percentiles_ms(values_ns, qs=(50, 99)) -> list[float]:
    if len(values_ns) == 0:
        return [float("nan")] * len(qs)
    return [float(v) * 1e-6 for v in np.percentile(np.asarray(values_ns, dtype=np.float64), qs)]


@dataclass
class LatencyStats:
    """Every frame's stage durations and every tick's timing, for the live summary and the final report."""

    stages: dict[str, list[int]] = field(default_factory=lambda: {k: [] for k in STAGES + DERIVED})
    lateness_ns: list[int] = field(default_factory=list)  # tick wake - deadline
    period_ns: list[int] = field(default_factory=list)  # between consecutive wakes
    exact_clock: bool = True

    def add_frame(self, stamps: FrameStamps) -> dict[str, int]:
        d = stage_durations_ns(stamps)
        for k, v in d.items():
            self.stages[k].append(v)
        self.exact_clock = self.exact_clock and stamps.same_clock
        return d

    def add_tick(self, lateness_ns: int, period_ns: int | None) -> None:
        self.lateness_ns.append(lateness_ns)
        if period_ns is not None:
            self.period_ns.append(period_ns)

    def summary(self, last: int | None = None, nominal_period_ns: int = 20_000_000) -> dict[str, float]:
        """p50/p99/max in ms of every stage, and of tick lateness and period error, over the last `last` samples."""
        s = slice(-last, None) if last else slice(None)
        out: dict[str, float] = {}
        for k, v in self.stages.items():
            p50, p99 = percentiles_ms(v[s])
            out[f"{k}_p50_ms"], out[f"{k}_p99_ms"] = p50, p99
            out[f"{k}_mean_ms"] = float(np.mean(v[s])) * 1e-6 if v[s] else float("nan")
            out[f"{k}_max_ms"] = float(np.max(v[s])) * 1e-6 if v[s] else float("nan")
        late = self.lateness_ns[s]
        out["lateness_p50_ms"], out["lateness_p99_ms"] = percentiles_ms(late)
        out["lateness_max_ms"] = float(np.max(late)) * 1e-6 if late else float("nan")
        err = np.abs(np.asarray(self.period_ns[s], dtype=np.float64) - nominal_period_ns)
        out["period_jitter_p50_ms"], out["period_jitter_p99_ms"] = percentiles_ms(err)
        out["period_jitter_max_ms"] = float(err.max()) * 1e-6 if err.size else float("nan")
        out["frames"] = len(self.stages["end_to_end"][s])
        out["ticks"] = len(late)
        return out
