"""Streaming retargeting speed on one core: frames/s and per-frame latency (p50, p99), warm-started IK.

Goals (retargeting issue): >= 500 frames/s; p99 latency <= 2 ms. Input: CMU 01_01 (../shared/data/bvh),
pushed frame by frame at 50 Hz as a live body tracker would deliver it, after the calibration frame.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

from _report import shared_data, verdict, write_section  # noqa: E402
from omniclone.retarget import StreamingRetargeter, load_human_motion  # noqa: E402

FPS_GOAL = 500.0
P99_GOAL_MS = 2.0


def main() -> None:
    data = shared_data()
    if data is None:
        print("../shared/data is absent: no BVH to stream; skipping")
        sys.exit(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        human = load_human_motion(data / "bvh" / "01_01.bvh")
    human = human[human.leading_reference_frames():].resample(50.0)
    runs = []
    load = os.getloadavg()[0]
    for _ in range(3):
        live = StreamingRetargeter(human.joint_names, skeleton=human.skeleton)
        live.push(human.positions[0], 0.0)  # calibration + first solve from the default pose
        lat = np.empty(human.num_frames - 1)
        cpu = np.empty(human.num_frames - 1)
        start, start_cpu = time.perf_counter(), time.thread_time()
        for i in range(1, human.num_frames):
            t, c = time.perf_counter(), time.thread_time()
            live.push(human.positions[i], i / 50.0)
            lat[i - 1], cpu[i - 1] = time.perf_counter() - t, time.thread_time() - c
        n = human.num_frames - 1
        runs.append((n / (time.thread_time() - start_cpu), n / (time.perf_counter() - start), cpu * 1e3, lat * 1e3))
    load = max(load, os.getloadavg()[0])
    fps, wall_fps, cpu, lat = max(runs, key=lambda r: r[0])
    p50, p99, worst = np.percentile(cpu, 50), np.percentile(cpu, 99), cpu.max()
    w50, w99 = np.percentile(lat, 50), np.percentile(lat, 99)
    print(f"CPU time: {fps:.0f} frames/s, latency p50 {p50:.3f} ms, p99 {p99:.3f} ms, max {worst:.3f} ms over {len(cpu)} frames; "
          f"wall clock: {wall_fps:.0f} frames/s, p50 {w50:.3f} ms, p99 {w99:.3f} ms (load average {load:.1f} on {os.cpu_count()} cores)")
    body = "\n".join(
        [
            f"Input: CMU 01_01.bvh (31-joint rig), {len(lat)} frames at 50 Hz pushed one by one into `StreamingRetargeter` "
            "(2 IK iterations per frame, warm started, joint and velocity limits, foot contact, floor correction, "
            "ReferenceFrame with body poses and velocities); best of 3 runs, one thread. Figures are the thread's CPU time "
            "per frame, which other processes on a shared machine inflate less than the wall clock (they still share caches and cores); wall-clock figures of the same run beside them "
            f"(load average during the run: {load:.1f} on {os.cpu_count()} cores).",
            "",
            "| figure | CPU time | wall clock | goal | verdict (CPU time) |",
            "|---|---:|---:|---:|---|",
            f"| frames per second | {fps:,.0f} | {wall_fps:,.0f} | >= {FPS_GOAL:.0f} | {verdict(fps, FPS_GOAL)} |",
            f"| latency p50 | {p50:.3f} ms | {w50:.3f} ms | | |",
            f"| latency p99 | {p99:.3f} ms | {w99:.3f} ms | <= {P99_GOAL_MS:.0f} ms | {verdict(p99, P99_GOAL_MS, higher_is_better=False)} |",
            f"| latency max | {worst:.3f} ms | {lat.max():.3f} ms | | |",
            "",
            "For scale (the issue's figures for the best-known open retargeter on this machine, LAFAN1-skeleton BVH): "
            "47-61 frames/s on one core, p99 36-49 ms per frame.",
        ]
    )
    write_section("retarget_streaming", "Streaming retargeting speed (retargeting issue)", body)


if __name__ == "__main__":
    main()
