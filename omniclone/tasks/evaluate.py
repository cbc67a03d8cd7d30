"""`omniclone task eval`: a VLA policy's success rate on a task scene, through `vla-serve`'s own loop.

Each trial draws a layout (seed + trial number), resets the simulated G1 in front of it where the scripted
operator's demonstration of that layout begins (`operator.operator_for(layout).frame(0)`, the pose the recorded
episodes start in: slightly crouched, arms at the sides), and serves the policy with `vla.serve.VLAServer` — chunk executor, FK bridge, tracker, at 50 Hz in real time
— until the task's success rule has held for `hold_s` or `max_seconds` pass. The trial's verdict is the
success rule at its end; its time to success is when that final holding began.
"""

from __future__ import annotations

import threading
import time
from dataclasses import asdict, dataclass
from typing import Callable

from omniclone.embodiment.task_layout import TASK_NAMES, sample_layout
from omniclone.tasks.operator import operator_for

POLL_S: float = 0.1


class TaskEvalError(RuntimeError):
    pass


@dataclass
class EvalSettings:
    task: str
    policy: str
    trials: int = 20
    seed: int = 1000  # layouts disjoint from `task record`'s default seeds 0..
    chunk: int = 16
    exec_steps: int = 8
    max_seconds: float = 30.0
    hold_s: float = 1.0
    controller: str = "default"
    inference: str = "process"


@dataclass
class TrialResult:
    seed: int
    success: bool
    time_to_success_s: float | None
    failure: str
    unmet: tuple[str, ...]  # the success rule's failed conditions (`TaskOutcome.unmet`)
    seconds: float
    chunks_executed: int
    chunks_invalid: int  # chunks the bridge rejected (out of range, too fast): a policy that never moves shows here
    inference_latency_ms_p50: float | None


def evaluate_policy(settings: EvalSettings, progress: Callable[[int, int, TrialResult], None] | None = None) -> dict:
    """Run `settings.trials` trials; returns the summary (SR, times, reasons, per-trial results)."""
    from omniclone.controller.spec import make_controller
    from omniclone.embodiment.actuation import actuation_of
    from omniclone.runtime.backend import BackendConfig, make_backend
    from omniclone.vla.executor import ExecutorConfig
    from omniclone.vla.open_policy import open_policy
    from omniclone.vla.serve import ServeConfig, VLAServer

    if settings.task not in TASK_NAMES:
        raise TaskEvalError(f"unknown task {settings.task!r}; expected one of {', '.join(TASK_NAMES)}")
    if settings.trials < 1 or settings.max_seconds <= 0:
        raise TaskEvalError(f"--trials must be >= 1 and --max-seconds > 0, got {settings.trials} and {settings.max_seconds}")
    executor = ExecutorConfig(chunk=settings.chunk, exec_steps=settings.exec_steps)
    controller_name, controller = make_controller(settings.controller, where="--")
    policy = open_policy(settings.policy, inference=settings.inference)
    backend = make_backend(BackendConfig(backend="sim", camera="render" if policy.needs_image else "none", scene=settings.task,
                                         scene_seed=settings.seed), actuation_of(controller))
    backend.connect()
    results: list[TrialResult] = []
    started = time.perf_counter()
    demonstrator = None  # the scripted operator of the latest layout: its IK solvers are reused
    try:
        for i in range(settings.trials):
            layout = sample_layout(settings.task, settings.seed + i)
            demonstrator = operator_for(layout, demonstrator)
            backend.reset_pose(demonstrator.frame(0), layout=layout)
            server = VLAServer(ServeConfig(executor=executor, task=layout.task_string, log_ticks=False), policy, backend, controller,
                               controller_name=controller_name, status_stream=None)
            result = _trial(server, backend, layout.seed, settings)
            results.append(result)
            if progress:
                progress(i + 1, settings.trials, result)
    finally:
        backend.disconnect()
        close = getattr(policy, "close", None)
        if close is not None:
            close()
    successes = [r for r in results if r.success]
    reasons: dict[str, int] = {}  # failed trials per unmet condition (a trial may fail on several)
    for r in results:
        for condition in r.unmet:
            reasons[condition] = reasons.get(condition, 0) + 1
    times = sorted(r.time_to_success_s for r in successes if r.time_to_success_s is not None)
    return {
        "task": settings.task,
        "policy": settings.policy,
        "controller": controller_name,
        "trials": len(results),
        "successes": len(successes),
        "success_rate": len(successes) / len(results),
        "time_to_success_s_median": times[len(times) // 2] if times else None,
        "failure_reasons": reasons,
        "chunk": settings.chunk,
        "exec": settings.exec_steps,
        "max_seconds": settings.max_seconds,
        "seeds": [r.seed for r in results],
        "wall_s": time.perf_counter() - started,
        "per_trial": [asdict(r) for r in results],
    }


def _trial(server, backend, seed: int, settings: EvalSettings) -> TrialResult:
    """Serve until the success rule has held `hold_s` or `max_seconds` pass (wall clock, as the robot's loop runs)."""
    stop = threading.Event()
    report: dict = {}
    thread = threading.Thread(target=lambda: report.update(server.run(settings.max_seconds, stop)), name="omniclone-task-eval")
    start = time.perf_counter()
    thread.start()
    holding_since: float | None = None
    while thread.is_alive():
        thread.join(POLL_S)
        outcome = backend.task_outcome()
        now = time.perf_counter() - start
        if outcome is not None and outcome.success:
            holding_since = now if holding_since is None else holding_since
            if now - holding_since >= settings.hold_s:
                stop.set()
        else:
            holding_since = None
    if server.fault is not None:
        raise TaskEvalError(f"trial seed {seed}: vla-serve stopped: {server.fault!r}") from server.fault
    final = backend.task_outcome()
    return TrialResult(seed=seed, success=final.success, time_to_success_s=holding_since if final.success else None,
                       failure="" if final.success else final.failure, unmet=final.unmet, seconds=time.perf_counter() - start,
                       chunks_executed=int(report.get("chunks_executed", 0)), chunks_invalid=int(report.get("chunks_invalid", 0)),
                       inference_latency_ms_p50=report.get("inference_latency_ms_p50"))
