"""The inference thread: runs a `ChunkPolicy` on observation snapshots so the control loop never waits.

The loop `submit`s at most one request at a time (it returns at once); the thread runs the policy
and leaves a `ChunkResult` (with the time from submission to result) for the loop to `poll` at
its next tick. A policy that raises gives an error result; the thread lives on.
"""

from __future__ import annotations

import logging
import threading
import time

from omniclone.vla.executor import ChunkResult
from omniclone.vla.policy import ChunkPolicy, PolicyObservation

logger = logging.getLogger(__name__)


class InferenceWorker:
    def __init__(self, policy: ChunkPolicy) -> None:
        self.policy = policy
        self._cond = threading.Condition()
        self._job: tuple[int, PolicyObservation, float] | None = None
        self._results: list[ChunkResult] = []
        self._busy = False
        self._stop = False
        self._thread: threading.Thread | None = None
        self.compute_s: list[float] = []  # policy time alone, per request

    def start(self) -> "InferenceWorker":
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="omniclone-vla-inference", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 30.0) -> None:
        with self._cond:
            self._stop = True
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    @property
    def busy(self) -> bool:
        with self._cond:
            return self._busy

    def submit(self, seq: int, observation: PolicyObservation) -> bool:
        """Queue one request; False (and nothing queued) while the previous one is still running."""
        with self._cond:
            if self._busy:
                return False
            self._busy = True
            self._job = (seq, observation, time.perf_counter())
            self._cond.notify_all()
        return True

    def poll(self) -> list[ChunkResult]:
        with self._cond:
            results, self._results = self._results, []
        return results

    def _run(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._job is not None or self._stop)
                if self._stop:
                    return
                seq, obs, submitted = self._job
                self._job = None
            start = time.perf_counter()
            try:
                actions = self.policy.predict_chunk(obs)
                error = None
            except Exception as exc:  # noqa: BLE001 - a failed request is reported, the thread serves the next
                actions, error = None, f"{type(exc).__name__}: {exc}"
                logger.warning("vla: inference request %d failed: %s", seq, error)
            done = time.perf_counter()
            self.compute_s.append(done - start)
            with self._cond:
                self._results.append(ChunkResult(seq, obs.tick, actions, done - submitted, error))
                self._busy = False
