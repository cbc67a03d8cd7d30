"""The bookkeeping of a CPU training run (DAgger, PPO): progress.jsonl, the progress bar, the wall-time budget, the save cadence."""

from __future__ import annotations

import json
import time
from pathlib import Path


class RunProgress:
    """Counts iterations and samples in `state` (kept in checkpoints), logs one JSON record per iteration, says when to save."""

    def __init__(self, run_dir: Path, state: dict, iterations: int, save_interval: int, max_minutes: float, desc: str, progress: bool) -> None:
        from tqdm import tqdm

        self.state, self.iterations, self.save_interval = state, iterations, save_interval
        self._log = (Path(run_dir) / "progress.jsonl").open("a")
        self._start = time.time() - state["wall_s"]
        self._deadline = time.time() + 60.0 * max_minutes if max_minutes > 0 else None
        self._bar = tqdm(total=iterations, initial=state["iteration"], desc=desc, unit="it", disable=not progress)
        self.out_of_time = False

    @property
    def running(self) -> bool:
        return self.state["iteration"] < self.iterations and not self.out_of_time

    def end_iteration(self, samples: int, record: dict, postfix: dict) -> bool:
        """Count an iteration of `samples` env steps, log `record` after the counters; True when a checkpoint is due."""
        s = self.state
        s["iteration"] += 1
        s["samples"] += samples
        s["wall_s"] = time.time() - self._start
        full = {"iteration": s["iteration"], "time": time.time(), "samples": s["samples"], "wall_s": round(s["wall_s"], 1), **record}
        self._log.write(json.dumps(full) + "\n")
        self._log.flush()
        self._bar.update(1)
        self._bar.set_postfix(**postfix)
        self.out_of_time = self._deadline is not None and time.time() > self._deadline
        return s["iteration"] % self.save_interval == 0 or s["iteration"] == self.iterations or self.out_of_time

    def close(self) -> None:
        self._bar.close()
        self._log.close()
