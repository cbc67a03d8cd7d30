"""FK of a 16-step action chunk to tracker references (issue 8: goal < 1 ms).

What is timed is what the executor does once per chunk: `FKBridge.references` on a 16-step plan of
random whole-body commands within the joint limits — forward kinematics of every step (30 links),
root height from foot contact, central-difference joint, root and link velocities continuing the
previous frame, 16 `ReferenceFrame`s. Also shown: the batched numpy FK of the same 16 configurations
alone (`g1_kinematics().fk`), which the bridge does not use at this batch size.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import time  # noqa: E402

import numpy as np  # noqa: E402
from _report import verdict, write_section  # noqa: E402

GOAL_MS = 1.0
REPS = 2000


def main() -> None:
    from omniclone.collect.layout import default_command
    from omniclone.embodiment.bodies import BODY_NAMES
    from omniclone.embodiment.g1 import joint_limits
    from omniclone.embodiment.kinematics import g1_kinematics
    from omniclone.vla.action_space import WAIST_QUAT, command_plan_vector
    from omniclone.vla.fk_bridge import FKBridge

    rng = np.random.default_rng(0)
    bridge = FKBridge()
    lim = joint_limits()
    stand = command_plan_vector(default_command().to_vector())
    plans = []
    for _ in range(64):
        plan = np.repeat(stand[None], 16, 0)
        plan[:, :29] = rng.uniform(lim.lower * 0.8, lim.upper * 0.8, size=29) + np.cumsum(rng.normal(0, 0.01, (16, 29)), axis=0)
        plan[:, :29] = lim.clamp(plan[:, :29])
        plans.append(plan)
    previous = bridge.references(plans[0], 0.0, np.zeros(2))[-1]
    for plan in plans[:20]:
        bridge.references(plan, 0.0, np.zeros(2), previous)
    times, cpu = np.empty(REPS), np.empty(REPS)
    for i in range(REPS):
        plan = plans[i % len(plans)]
        c0, t0 = time.thread_time(), time.perf_counter()
        bridge.references(plan, 0.0, np.zeros(2), previous)
        times[i], cpu[i] = time.perf_counter() - t0, time.thread_time() - c0
    ms, cpu_ms = 1e3 * times, 1e3 * cpu
    cpu_p99 = float(np.percentile(cpu_ms, 99))
    kin = g1_kinematics()
    batched = np.empty(300)
    for i in range(300):
        plan = plans[i % len(plans)]
        t0 = time.perf_counter()
        kin.fk(np.zeros((16, 3)), np.tile([1.0, 0, 0, 0], (16, 1)), plan[:, :29])
        batched[i] = time.perf_counter() - t0
    pin, model = kin.pin, kin.model
    data = model.createData()
    frames = [model.getFrameId(b, pin.FrameType.BODY) for b in BODY_NAMES]
    pinocchio = np.empty(300)
    for i in range(300):
        plan = plans[i % len(plans)]
        qs = [kin.to_pinocchio_q(np.zeros(3), plan[j, WAIST_QUAT], plan[j, :29]) for j in range(16)]
        t0 = time.perf_counter()
        for q in qs:  # positions and rotation matrices of the 30 links only
            pin.framesForwardKinematics(model, data, q)
            np.array([data.oMf[f].translation for f in frames]), [data.oMf[f].rotation for f in frames]
        pinocchio[i] = time.perf_counter() - t0
    load = os.getloadavg()
    p50, p99 = float(np.percentile(ms, 50)), float(np.percentile(ms, 99))
    print(f"FK bridge, 16-step chunk -> references: p50 {p50:.3f} ms, p99 {p99:.3f} ms, max {ms.max():.3f} ms ({REPS} chunks)")
    print(f"  CPU time of this thread per chunk (what preemption by other jobs does not inflate): p99 {cpu_p99:.3f} ms")
    print(f"batched numpy FK of the 16 configurations alone: p50 {1e3 * np.median(batched):.3f} ms")
    print(f"Pinocchio FK of the 16 configurations alone (framesForwardKinematics per step, 30 link placements read): p50 {1e3 * np.median(pinocchio):.3f} ms")
    print(f"load average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f}")
    body = f"""FK of a 16-step joint-space chunk to the tracker's reference frames (`FKBridge.references`: forward
kinematics of each step, foot-contact root height, joint/root/link velocities, 16 `ReferenceFrame`s), {REPS}
chunks of random whole-body commands, one thread. Load average during the run {load[0]:.2f} (1 min) on this
shared 2-core machine: other helpers' jobs were running.

| figure | value | goal | verdict |
|---|---|---|---|
| FK of a 16-step chunk to tracker references, p50 | {p50:.3f} ms | < {GOAL_MS:g} ms | {verdict(p50, GOAL_MS, higher_is_better=False)} |
| same, p99 | {p99:.3f} ms | < {GOAL_MS:g} ms | {verdict(p99, GOAL_MS, higher_is_better=False)} |
| same, p99 of the thread's CPU time (wall time less preemption by other jobs) | {cpu_p99:.3f} ms | < {GOAL_MS:g} ms | {verdict(cpu_p99, GOAL_MS, higher_is_better=False)} |
| batched numpy FK of the same 16 configurations alone (not used here), p50 | {1e3 * np.median(batched):.3f} ms | — | — |
| Pinocchio `framesForwardKinematics` of the same 16 configurations, 30 link placements read (not used here), p50 | {1e3 * np.median(pinocchio):.3f} ms | — | — |

The bridge runs MuJoCo's `mj_kinematics` per step on the MJCF (~20 us each; equal to the batched FK to
1e-15 m and to Pinocchio's model of the same MJCF to 1e-9 m, both tested): at a batch of 16 the batched
numpy FK pays its per-call overhead on every link, and Pinocchio's frames cost a Python call each to read."""
    write_section("vla_fk", "VLA bridge: FK of an action chunk", body)


if __name__ == "__main__":
    main()
