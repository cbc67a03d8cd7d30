"""50 Hz control-loop deadline misses while a policy with >= 300 ms inference latency is served (issue 8: goal 0 in 60 s).

The full closed loop of `omniclone vla-serve` on the simulated G1: the head camera rendered at 30 Hz
(480x640), the state, the task -> ACT (ResNet-18 + transformer at 480x640, chunk 100, executed 8 at
a time) -> FK bridge -> tracker (`--controller auto`) -> physics, for 60 s per run:

1. `--inference process` (vla-serve's default): the checkpoint runs in a child `omniclone
   vla-policy-server`, reached over Isaac-GR00T's protocol on loopback (also how a GPU policy server is used);
2. `--inference thread`: the checkpoint runs in vla-serve's own inference thread (CPU-bound, sharing the
   interpreter lock with the control thread: the hard case).

The ACT weights are freshly initialised (this machine has no trained VLA): its inference cost is that
of a trained one. A deadline miss is a tick whose work ended after the next tick was due, or a tick
that never ran (the clock skipped it). The machine is shared with other helpers' CPU work: the load
average is sampled through each run and reported.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
from pathlib import Path  # noqa: E402

from _report import verdict, write_section  # noqa: E402

SECONDS = 60.0
CHUNK, EXEC = 100, 8


class LoadSampler:
    """The 1-minute load average every few seconds while a run lasts."""

    def __init__(self, every_s: float = 5.0) -> None:
        self.samples: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(every_s,), daemon=True)

    def _run(self, every_s: float) -> None:
        while not self._stop.wait(every_s):
            self.samples.append(os.getloadavg()[0])

    def __enter__(self):
        self.samples.append(os.getloadavg()[0])
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.samples.append(os.getloadavg()[0])


def serve(policy, seconds: float, realtime: bool) -> dict:
    from omniclone.controller.spec import make_controller
    from omniclone.runtime.sim_backend import SimBackend
    from omniclone.vla.executor import ExecutorConfig
    from omniclone.vla.serve import ServeConfig, VLAServer

    name, controller = make_controller("auto")
    backend = SimBackend(camera="render", camera_priority=9 if realtime else 0)
    backend.connect()
    config = ServeConfig(executor=ExecutorConfig(chunk=CHUNK, exec_steps=EXEC), task="stand and look at the table",
                         realtime_priority=10 if realtime else 0, log_ticks=False)
    try:
        with LoadSampler() as load:
            report = VLAServer(config, policy, backend, controller, controller_name=name, status_stream=sys.stderr).run(seconds)
        report["camera_frames"] = backend.frames
    finally:
        backend.disconnect()
    report["load"] = load.samples
    return report


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=SECONDS)
    parser.add_argument("--policy", help="a LeRobot checkpoint to serve instead of an untrained ACT")
    parser.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = parser.parse_args()

    from omniclone.vla.lerobot_policy import LeRobotChunkPolicy
    from omniclone.vla.policy_process import PolicyProcess
    from omniclone.vla.untrained import untrained_act_checkpoint

    tmp = tempfile.TemporaryDirectory()
    path = Path(args.policy) if args.policy else untrained_act_checkpoint(Path(tmp.name) / "act", chunk_size=CHUNK)
    runs = {}
    process = PolicyProcess(path, "cpu", threads=1)
    try:
        runs["--inference process"] = serve(process, args.seconds, realtime=True)
    finally:
        process.close()
    runs["--inference thread"] = serve(LeRobotChunkPolicy(path, "cpu", threads=1), args.seconds, realtime=True)
    tmp.cleanup()

    rows = []
    for name, r in runs.items():
        misses = r["deadline_misses"] + r["skipped_deadlines"]
        load = r["load"]
        print(f"{name}: {r['ticks']} ticks, {misses} deadline misses ({r['deadline_misses']} late, {r['skipped_deadlines']} skipped); "
              f"inference p50 {r['inference_latency_ms_p50']:.0f} ms (max {r['inference_latency_ms_max']:.0f}); chunks "
              f"{r['chunks_executed']} executed, {r['chunks_stale']} stale; tick work p99 {r['tick_work_ms_p99']:.2f} ms, "
              f"max {r['tick_work_ms_max']:.2f} ms; SCHED_FIFO {r['realtime_priority']}; load {min(load):.2f}-{max(load):.2f}")
        rows.append(
            f"| {name} | {args.seconds:g} s, {r['ticks']} ticks | {r['inference_latency_ms_p50']:.0f} ms (max {r['inference_latency_ms_max']:.0f}) "
            f"| {r['chunks_executed']} / {r['chunks_stale']} | {r['tick_work_ms_p99']:.2f} / {r['tick_work_ms_max']:.2f} ms "
            f"| {r['wake_late_ms_p99']:.2f} ms | {min(load):.1f}-{max(load):.1f} | **{misses}** | 0 | {verdict(misses, 0, higher_is_better=False)} |"
        )
    body = f"""The closed loop of `omniclone vla-serve` on the simulated G1 ({args.seconds:g} s per run): head camera rendered at
30 Hz (480x640), state and task -> ACT at 480x640 (chunk {CHUNK}, executed {EXEC} at a time; freshly initialised
weights, the inference cost of a trained one) -> FK bridge -> `--controller auto` -> physics.
`--inference process` (the default): the checkpoint runs in a child `omniclone vla-policy-server` reached over
Isaac-GR00T's protocol on loopback; `--inference thread`: in vla-serve's own inference thread (one torch
thread, sharing the interpreter lock with the control thread). The control thread ran under SCHED_FIFO
(permitted here). A miss is a tick
that ended after the next one was due, or one the clock skipped. Load: the 1-minute load average sampled
every 5 s on this shared 2-core machine, where other helpers' jobs (training, tests) were running.

| run | length | inference latency p50 (max) | chunks executed / stale | tick work p99 / max | wake-up late p99 | load average | deadline misses | goal | verdict |
|---|---|---|---|---|---|---|---|---|---|
{chr(10).join(rows)}

Inference this slow (longer than a 16-step chunk lasts) is why the run serves a 100-step chunk: with
`--chunk 16` every chunk would be stale and the robot would hold, the loop's timing unchanged."""
    if not args.no_write:
        write_section("vla_deadlines", "VLA serving: 50 Hz deadlines under a slow policy", body)


if __name__ == "__main__":
    main()
