"""G1Sim policy steps per second (PD at physics rate, 4 substeps, state read every step) against bare
`mj_step` on the same model in the same run.

Goal (foundation issue): G1Sim >= 80 % of bare mj_step throughput.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import time  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from _report import verdict, write_section  # noqa: E402
from omniclone.embodiment import DEFAULT_JOINT_POS  # noqa: E402
from omniclone.sim import G1Sim  # noqa: E402

GOAL = 0.80
EPISODE = 50  # policy steps between resets (1 s), so both loops see the same standing-and-sagging states
POLICY_STEPS = 3000


def targets(k: int) -> np.ndarray:
    return DEFAULT_JOINT_POS + 0.1 * np.sin(0.1 * k)


def bare(sim: G1Sim) -> float:
    m, d = sim.model, sim.data
    key = m.key("default").id
    elapsed = 0.0
    for k in range(POLICY_STEPS):
        if k % EPISODE == 0:
            mujoco.mj_resetDataKeyframe(m, d, key)
        t = time.perf_counter()
        d.ctrl[:29] = targets(k)
        for _ in range(4):
            mujoco.mj_step(m, d)
        elapsed += time.perf_counter() - t
    return POLICY_STEPS / elapsed


def ours(sim: G1Sim) -> float:
    elapsed = 0.0
    for k in range(POLICY_STEPS):
        if k % EPISODE == 0:
            sim.reset()
        t = time.perf_counter()
        sim.step(targets(k))
        sim.state()
        elapsed += time.perf_counter() - t
    return POLICY_STEPS / elapsed


def main() -> None:
    sim = G1Sim()
    results = {"bare": [], "g1sim": []}
    for _ in range(3):  # interleaved, best of three, so both see the same machine load
        results["bare"].append(bare(sim))
        results["g1sim"].append(ours(sim))
    b, g = max(results["bare"]), max(results["g1sim"])
    ratio = g / b
    print(f"bare mj_step: {b:,.0f} policy steps/s ({4 * b:,.0f} physics steps/s)")
    print(f"G1Sim.step + state(): {g:,.0f} policy steps/s = {100 * ratio:.1f} % of bare")
    body = "\n".join(
        [
            "| loop | policy steps/s (50 Hz control, 4 physics steps) | real-time factor |",
            "|---|---:|---:|",
            f"| bare `mj_step` x4, ctrl written | {b:,.0f} | {b / 50:,.0f}x |",
            f"| `G1Sim.step` + `G1Sim.state()` (positions, velocities, IMU, 30 body poses and velocities) | {g:,.0f} | {g / 50:,.0f}x |",
            "",
            f"G1Sim / bare = {100 * ratio:.1f} %; goal >= {100 * GOAL:.0f} %: {verdict(ratio, GOAL)}. "
            f"Same model (G1 + head), same targets, reset every {EPISODE} steps, {POLICY_STEPS} steps per run, best of 3 interleaved runs.",
        ]
    )
    write_section("g1sim_throughput", "G1Sim stepping speed (foundation)", body)


if __name__ == "__main__":
    main()
