"""What the live view (`--view`) costs a 50 Hz loop: `LiveView.log_tick` per call, and the logging thread's work.

A loop at 50 Hz (absolute deadlines, `FixedRateClock`) steps the simulated G1 and hands each tick's state
and a reference without body poses (the view computes them) to `log_tick`, for `SECONDS`, once saving to
an .rrd only and once also streaming to the web viewer served on loopback. Reported: log_tick p50/p99/max
(the loop's cost), the logging thread's batch time and its share of one core, ticks dropped, and the
loop's wake-up lateness p99 with and without the view.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import socket  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from _report import verdict, write_section  # noqa: E402
from omniclone.embodiment import DEFAULT_JOINT_POS  # noqa: E402
from omniclone.motion.frame import ReferenceFrame  # noqa: E402
from omniclone.sim.g1sim import G1Sim, G1SimConfig  # noqa: E402
from omniclone.runtime.rate import FixedRateClock, current_scheduling, restore_scheduling, set_realtime_priority  # noqa: E402
from omniclone.viz.live_view import LiveView, LiveViewConfig  # noqa: E402

SECONDS = 8.0
GOAL_P99_US = 200.0  # issue 16's live view: logging must not slow the 50 Hz loop (1 % of a 20 ms tick)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run(view: LiveView | None, realtime: bool) -> dict:
    """The loop on this thread, under SCHED_FIFO when `realtime` (as `teleop serve --realtime` and `vla-serve` run
    it); the view, opened before, keeps its logging thread at normal priority like the servers' views."""
    saved = current_scheduling()
    if realtime:
        set_realtime_priority(50)
    try:
        return _run(view)
    finally:
        restore_scheduling(saved)


def _run(view: LiveView | None) -> dict:
    sim = G1Sim(G1SimConfig())
    sim.reset(None)
    z3, z29 = np.zeros(3), np.zeros(29)
    clock = FixedRateClock(50.0)
    cost_us, late_ms = [], []
    n = int(SECONDS * 50)
    t0 = time.perf_counter()
    for k in range(n):
        tick = clock.wait()
        late_ms.append(tick.lateness_ns / 1e6)
        targets = DEFAULT_JOINT_POS + 0.2 * np.sin(k / 25.0)
        sim.step(targets)
        state = sim.state()
        ref = ReferenceFrame(state.time, state.root_pos + 0.02, state.root_quat, targets, z29, z3, z3)
        if view is not None:
            t = time.perf_counter_ns()
            view.log_tick(k, state, ref, {"policy": 1.0, "network": 0.2}, mode="tracking")
            cost_us.append((time.perf_counter_ns() - t) / 1e3)
    wall = time.perf_counter() - t0
    sim.close()
    out = {"late_p99_ms": float(np.percentile(late_ms, 99)), "wall_s": wall}
    if view is not None:
        view.close()
        c = np.asarray(cost_us)
        s = view.stats()
        out.update(p50=float(np.percentile(c, 50)), p99=float(np.percentile(c, 99)), max=float(c.max()), dropped=view.dropped,
                   batch_p50=s["batch_ms_p50"], batch_max=s["batch_ms_max"], share=sum(view.batch_ms) / 1e3 / wall, poses=view.logged_poses)
    return out


def main() -> None:
    sys.setswitchinterval(0.0005)  # as teleop serve and vla-serve do while serving: the GIL changes hands within 0.5 ms
    tmp = Path(tempfile.mkdtemp())
    probe = current_scheduling()
    can_rt = set_realtime_priority(50).startswith("SCHED_FIFO")
    restore_scheduling(probe)
    rows, worst = [], 0.0
    for realtime in (False, True) if can_rt else (False,):
        prio = "SCHED_FIFO 50" if realtime else "normal"
        base = run(None, realtime)
        view_prio = 48 if realtime else 0  # as the CLIs set it: two below the loop's
        saved = run(LiveView(LiveViewConfig(serve=False, save_path=tmp / "a.rrd", thread_priority=view_prio)).__enter__(), realtime)
        served = run(LiveView(LiveViewConfig(serve=True, web_port=_free_port(), grpc_port=_free_port(), save_path=tmp / "b.rrd",
                                             thread_priority=view_prio)).__enter__(), realtime)
        for name, r in (("saved to .rrd", saved), ("served on loopback + saved", served)):
            print(f"{prio}, {name}: log_tick p50 {r['p50']:.1f} us, p99 {r['p99']:.1f} us, max {r['max']:.0f} us; logging thread batch "
                  f"p50 {r['batch_p50']:.1f} ms (max {r['batch_max']:.1f}), {100 * r['share']:.1f} % of a core; {r['poses']} poses; "
                  f"dropped {r['dropped']}; loop lateness p99 {r['late_p99_ms']:.2f} ms (without view {base['late_p99_ms']:.2f})")
            rows.append(f"| {prio} | {name} | {r['p50']:.1f} | {r['p99']:.1f} | {r['max']:.0f} | {r['batch_p50']:.1f} / {r['batch_max']:.1f} | "
                        f"{100 * r['share']:.1f} % | {r['poses'] / SECONDS:.1f} | {r['dropped']} | {r['late_p99_ms']:.2f} |")
            worst = max(worst, r["p99"]) if realtime or not can_rt else worst
        rows.append(f"| {prio} | none | | | | | | | | {base['late_p99_ms']:.2f} |")
    body = "\n".join([
        f"{SECONDS:g} s of a 50 Hz loop stepping the simulated G1, the view fed every tick (state with body poses, a reference "
        "without: the logging thread runs its FK), default 15 Hz 3-D poses; the loop at normal priority, then under "
        "SCHED_FIFO as the servers run it where permitted, the view's logging thread then two priorities below the loop "
        "(as `--view` sets it beside `teleop serve --realtime` and `vla-serve`).",
        "",
        "| loop priority | view | log_tick p50 (us) | p99 (us) | max (us) | logging thread batch p50 / max (ms) | its share of a core | 3-D poses/s | ticks dropped | loop lateness p99 (ms) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
        *rows,
        "",
        f"Goal log_tick p99 <= {GOAL_P99_US:g} us{' under SCHED_FIFO' if can_rt else ''}: "
        f"{verdict(worst, GOAL_P99_US, higher_is_better=False)} (worst {worst:.1f} us). "
        "log_tick copies the tick's arrays into a bounded queue; rerun's encoding runs on the logging thread and the "
        "viewer in its own process. At normal priority on a shared 2-core machine those compete with the loop for the "
        "cores (its lateness and log_tick's tail grow with the load); under SCHED_FIFO the loop preempts them, and the "
        "logging thread, real-time itself, is never stalled by other processes while it holds the GIL.",
    ])
    write_section("live_view_cost", "Live view: cost to the 50 Hz loop (teleop serve / vla-serve --view)", body)


if __name__ == "__main__":
    main()
