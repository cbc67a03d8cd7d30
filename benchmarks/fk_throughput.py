"""Batched forward kinematics throughput on one core: configurations/s for the 14 tracked bodies.

Goal (foundation issue): >= 100,000 configurations/s on one core.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time  # noqa: E402

import numpy as np  # noqa: E402

from _report import verdict, write_section  # noqa: E402
from omniclone import rotations as rot  # noqa: E402
from omniclone.embodiment import TRACKED_BODIES, joint_limits  # noqa: E402
from omniclone.embodiment.kinematics import g1_kinematics  # noqa: E402

GOAL = 100_000


def measure(batch: int, bodies, repeats: int = 5) -> float:
    rng = np.random.default_rng(0)
    lim = joint_limits()
    q = rng.uniform(lim.lower, lim.upper, size=(batch, 29))
    rp = rng.normal(size=(batch, 3))
    rq = rot.quat_normalize(rng.normal(size=(batch, 4)))
    kin = g1_kinematics()
    kin.fk(rp[:10], rq[:10], q[:10], bodies)
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        kin.fk(rp, rq, q, bodies)
        best = min(best, time.perf_counter() - t)
    return batch / best


def main() -> None:
    rows = []
    for batch in (1_000, 10_000, 100_000):
        tracked = measure(batch, TRACKED_BODIES)
        every = measure(batch, None)
        rows.append((batch, tracked, every))
        print(f"batch {batch:>7}: {tracked:>10,.0f} configs/s (14 tracked bodies), {every:>10,.0f} configs/s (all 30)")
    best = max(r[1] for r in rows)
    body = "\n".join(
        [
            "| batch | configs/s, 14 tracked bodies | configs/s, all 30 links |",
            "|---:|---:|---:|",
            *[f"| {b:,} | {t:,.0f} | {e:,.0f} |" for b, t, e in rows],
            "",
            f"Goal >= {GOAL:,} configs/s on one core: {verdict(best, GOAL)} (best {best:,.0f}). "
            "numpy, float64, positions and w-x-y-z quaternions, one pass down the tree vectorised over the batch.",
        ]
    )
    write_section("fk_throughput", "Batched forward kinematics (foundation)", body)


if __name__ == "__main__":
    main()
