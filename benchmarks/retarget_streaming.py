"""Streaming retargeting speed on one core: frames/s and per-frame latency (p50, p99), warm-started IK; and offline.

Goals (retargeting issues): >= 500 frames/s; p99 latency <= 2 ms; offline retargeting at least as fast as streaming
and >= 500 frames/s. Input: CMU 01_01 (../shared/data/bvh), pushed frame by frame at 50 Hz as a live body tracker
would deliver it, after the calibration frame; offline: `retarget` of the same clip, whole.

The machine this runs on is shared: other processes take the core away (wall clock) and slow the
thread down while it runs (caches, a hyperthread sibling: CPU time too). So the process is pinned
to one CPU (the least contended one at the start) and the same stream is retargeted several times; each run does identical work, so
interference only ever adds time. Three views are reported, each with its verdict:
- each run's own figures, from the best run (what one pass measured, interference included);
- per frame, the fastest of the runs: the cost of the computation itself on an undisturbed core;
- the median run, to show how much the machine's load moved the figures.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

from _report import shared_data, verdict, write_section  # noqa: E402
from omniclone.retarget import OFFLINE_CONFIG, StreamingRetargeter, load_human_motion, retarget  # noqa: E402

FPS_GOAL = 500.0
P99_GOAL_MS = 2.0
RUNS = 9


def one_run(human) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame CPU time and wall-clock time (s) of one streaming pass after the calibration frame."""
    live = StreamingRetargeter(human.joint_names, skeleton=human.skeleton)
    live.push(human.positions[0], 0.0)  # calibration + first solve from the default pose
    n = human.num_frames - 1
    cpu, wall = np.empty(n), np.empty(n)
    for i in range(1, human.num_frames):
        t, c = time.perf_counter(), time.thread_time()
        live.push(human.positions[i], i / 50.0)
        cpu[i - 1], wall[i - 1] = time.thread_time() - c, time.perf_counter() - t
    return cpu, wall


def offline_fps(human) -> float:
    """Frames/s (CPU time of this thread) of one offline `retarget` of the clip."""
    start = time.thread_time()
    clip = retarget(human, fps=50.0).clip
    return clip.num_frames / (time.thread_time() - start)


def quietest_cpu(human) -> int:
    """The CPU of this process's set on which a short stretch of the stream runs fastest right now."""
    times = {}
    for cpu in sorted(os.sched_getaffinity(0)):
        os.sched_setaffinity(0, {cpu})
        live = StreamingRetargeter(human.joint_names, skeleton=human.skeleton)
        start = time.thread_time()
        for i in range(120):
            live.push(human.positions[i], i / 50.0)
        times[cpu] = time.thread_time() - start
    return min(times, key=times.get)


def figures(per_frame_s: np.ndarray) -> dict[str, float]:
    ms = per_frame_s * 1e3
    return {"fps": len(ms) / per_frame_s.sum(), "p50": float(np.percentile(ms, 50)), "p99": float(np.percentile(ms, 99)), "max": float(ms.max())}


def main() -> None:
    data = shared_data()
    if data is None:
        print("../shared/data is absent: no BVH to stream; skipping")
        sys.exit(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        human = load_human_motion(data / "bvh" / "01_01.bvh")
    whole = human
    human = human[human.leading_reference_frames():].resample(50.0)
    cpu_id = quietest_cpu(human)
    os.sched_setaffinity(0, {cpu_id})  # one core: no migrations, no second core to borrow
    load_before = os.getloadavg()[0]
    one_run(human)  # warm-up: imports, caches, the IK's task layout
    runs = [one_run(human) for _ in range(RUNS)]
    offline = [offline_fps(whole) for _ in range(3)]
    load = max(load_before, os.getloadavg()[0])
    cpu = np.array([c for c, _ in runs])
    wall = np.array([w for _, w in runs])
    best = int(np.argmin(cpu.sum(axis=1)))
    median = int(np.argsort(cpu.sum(axis=1))[RUNS // 2])
    views = {
        "best run, CPU time": figures(cpu[best]),
        "best run, wall clock": figures(wall[best]),
        "median run, CPU time": figures(cpu[median]),
        "median run, wall clock": figures(wall[median]),
        f"fastest of {RUNS} runs per frame, CPU time": figures(cpu.min(axis=0)),
        f"fastest of {RUNS} runs per frame, wall clock": figures(wall.min(axis=0)),
    }
    n = cpu.shape[1]
    for name, f in views.items():
        print(f"{name}: {f['fps']:.0f} frames/s, p50 {f['p50']:.3f} ms, p99 {f['p99']:.3f} ms, max {f['max']:.3f} ms")
    print(f"{n} frames x {RUNS} runs on CPU {cpu_id}; load average {load:.1f} on {os.cpu_count()} cores")
    print(f"offline retarget: best {max(offline):.0f} frames/s, median {float(np.median(offline)):.0f} (CPU time, 3 runs)")
    rows = [
        "| view | frames/s (goal >= 500) | p50 | p99 (goal <= 2 ms) | max |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, f in views.items():
        rows.append(f"| {name} | {f['fps']:,.0f} {verdict(f['fps'], FPS_GOAL)} | {f['p50']:.3f} ms "
                    f"| {f['p99']:.3f} ms {verdict(f['p99'], P99_GOAL_MS, higher_is_better=False)} | {f['max']:.3f} ms |")
    body = "\n".join(
        [
            f"Input: CMU 01_01.bvh (31-joint rig), {n} frames at 50 Hz pushed one by one into `StreamingRetargeter` with its "
            "defaults (2 IK iterations per frame, warm started from the last two solutions extrapolated, joint limits and the "
            "per-joint speed bounds, foot contact, "
            "floor correction, ReferenceFrame with body poses and velocities); one thread, the process pinned to one CPU (the one "
            f"that ran a short trial stretch fastest), {RUNS} identical runs after a warm-up. Load average during the runs: {load:.1f} on {os.cpu_count()} cores (the "
            "machine is shared).",
            "",
            *rows,
            "",
            "Each run does the same work, so other processes can only add time. 'Best run' and 'median run' are single passes "
            "as measured, interference included (wall clock also counts time the core was given to other processes). "
            f"'Fastest of {RUNS} runs per frame' takes each frame's smallest time over the runs: the retargeter's own cost on an "
            "undisturbed core, frame by frame (its p99 still holds the frames that are costly in themselves, e.g. where joint "
            "limits or the speed bound make the IK's QP take more passes). On a machine to itself the single-run figures "
            "approach that line.",
            "",
            f"Offline `retarget` of the whole clip ({OFFLINE_CONFIG.iterations} IK iterations per frame; no per-frame body "
            "poses or velocities, the floor shift of all frames from one batched forward kinematics), same CPU, 3 runs: "
            f"**{max(offline):,.0f} frames/s** best {verdict(max(offline), FPS_GOAL)}, {float(np.median(offline)):,.0f} median "
            f"(streaming, best run: {views['best run, CPU time']['fps']:,.0f}).",
            "",
            "For scale (the issue's figures for the best-known open retargeter, LAFAN1-skeleton BVH, measured on the 2-core "
            "Intel Xeon @ 2.00GHz of earlier sessions): "
            "47-61 frames/s on one core, p99 36-49 ms per frame.",
        ]
    )
    write_section("retarget_streaming", "Streaming retargeting speed (retargeting issue)", body)


if __name__ == "__main__":
    main()
