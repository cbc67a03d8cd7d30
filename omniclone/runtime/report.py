"""Statistics, the live status line and the JSONL log of a robot loop (`runtime.loop`), shared by every command.

`LoopStats` is an observer of the kernel: per tick it keeps the wake lateness, the work time, the
stage times and deadline misses. `StatusLog` writes the JSONL log (start record, ticks, events,
summaries, the end report and a `.summary.json` beside it) and the status line: redrawn in place
on a terminal, one line per update elsewhere.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from omniclone.runtime.loop import STAGES, TickRecord


def percentiles(values, *qs: float) -> list[float | None]:
    """The `qs` percentiles of `values` (None each when empty)."""
    if len(values) == 0:
        return [None] * len(qs)
    arr = np.asarray(values, dtype=np.float64)
    return [float(np.percentile(arr, q)) for q in qs]


@dataclass
class LoopStats:
    """Every tick's timing (ms), kept up to `history` ticks; counters for all of them."""

    history: int = 1_000_000
    ticks: int = 0
    deadline_misses: int = 0  # ticks whose work ended after the next tick was due
    limited_ticks: int = 0  # ticks where a limit changed a target
    errors: int = 0  # ticks whose reference, controller or limits failed (the last targets held)
    last_error: str | None = None
    max_work_ms: float = 0.0
    work_ms: list[float] = field(default_factory=list)
    late_ms: list[float] = field(default_factory=list)
    stage_ms: dict[str, list[float]] = field(default_factory=lambda: {k: [] for k in STAGES})

    def __call__(self, record: TickRecord) -> None:
        self.ticks += 1
        work = record.work_ns / 1e6
        self.max_work_ms = max(self.max_work_ms, work)
        self.deadline_misses += record.deadline_missed
        self.limited_ticks += bool(record.limited is not None and record.limited.any)
        if record.error is not None:
            self.errors += 1
            self.last_error = record.error
        if len(self.work_ms) < self.history:
            self.work_ms.append(work)
            self.late_ms.append(max(0, record.tick.lateness_ns) / 1e6)
            for k, v in record.stages_ns.items():
                self.stage_ms[k].append(v / 1e6)

    def summary(self) -> dict[str, Any]:
        """Counters, work time (p50/p99/max) and wake lateness (p99) in ms."""
        work = percentiles(self.work_ms, 50, 99) if self.work_ms else [0.0, 0.0]
        late = percentiles(self.late_ms, 99) if self.late_ms else [0.0]
        return {
            "ticks": self.ticks,
            "deadline_misses": self.deadline_misses,
            "errors": self.errors,
            "limited_ticks": self.limited_ticks,
            "tick_ms_p50": work[0],
            "tick_ms_p99": work[1],
            "tick_ms_max": self.max_work_ms,
            "wake_late_ms_p99": late[0],
            "last_error": self.last_error,
        }

    def stage_summary(self) -> dict[str, dict[str, float | None]]:
        """p50 / p99 / max (ms) of every kernel stage."""
        out = {}
        for k, v in self.stage_ms.items():
            p50, p99 = percentiles(v, 50, 99)
            out[k] = {"p50_ms": p50, "p99_ms": p99, "max_ms": max(v) if v else None}
        return out


class StatusLog:
    """A loop's JSONL log and status line (either may be off: `path` / `stream` None)."""

    def __init__(self, path: Path | None, stream: TextIO | None) -> None:
        self.path = Path(path) if path is not None else None
        self.stream = stream
        self._log: TextIO | None = None

    @property
    def logging(self) -> bool:
        return self._log is not None

    def open(self, start: dict[str, Any]) -> None:
        """Create the log (and its folder) and write the start record."""
        if self.path is None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._log = self.path.open("w", buffering=1 << 16)
        self.write({"type": "start", "wall_time": time.time(), **start})

    def write(self, record: dict[str, Any]) -> None:
        if self._log is not None:
            self._log.write(json.dumps(record, default=jsonable) + "\n")

    def status(self, line: str, record: dict[str, Any]) -> None:
        """A status update: the line on the stream, a summary record in the log, and the log onto the disk."""
        self.say(line)
        if self._log is not None:
            self.write({"type": "summary", **record, "line": line})
            self._log.flush()

    def say(self, line: str, newline: bool = False) -> None:
        """The status line (redrawn in place on a terminal); `newline` prints a message that stays."""
        out = self.stream
        if out is None:
            return
        tty = getattr(out, "isatty", lambda: False)()
        if tty and not newline:
            out.write("\r" + line + "\033[K")
        else:
            out.write(("\r\033[K" if tty else "") + line + "\n")
        out.flush()

    def close(self, report: dict[str, Any], last_line: str) -> None:
        """The end record, the last status line, and `<log>.summary.json`."""
        self.write({"type": "end", **report})
        self.say(last_line, newline=True)
        if self._log is not None:
            self._log.close()
            self._log = None
            self.path.with_suffix(".summary.json").write_text(json.dumps(report, indent=2, default=jsonable))


def jsonable(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return str(x)
