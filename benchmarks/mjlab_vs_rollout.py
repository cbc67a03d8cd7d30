"""mjlab's CPU throughput against bare MuJoCo C stepping of the same model with `mujoco.rollout` on 2 threads.

mjlab side: the OmniClone tracking env (MuJoCo Warp on the CPU device) stepped with zero
actions, no learning - env steps/s with everything an env step does (4 physics substeps,
commands, observations, rewards). Physics-only side: `mujoco.rollout` of G1Sim's model
without head (the same MJCF, actuators and solver settings as mjlab's G1; a sim2sim test keeps
them equal) on 2 threads, 4 physics steps per env step, open loop, from the standing pose.
No goal: the ratio decides whether a MuJoCo-C CPU training path is worth building later.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from mujoco import rollout  # noqa: E402

from _report import write_section  # noqa: E402
from omniclone.embodiment import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT  # noqa: E402
from omniclone.motion import MotionClip, save_motion  # noqa: E402
from omniclone.sim import G1Sim, G1SimConfig  # noqa: E402

ENV_COUNTS = (64, 256)
MJLAB_STEPS = 15
ROLLOUT_BATCH = 256
ROLLOUT_ENV_STEPS = 50  # per trajectory (x4 physics steps)


def mjlab_env_steps_per_s(motion: Path, num_envs: int) -> float:
    import torch
    from mjlab.envs import ManagerBasedRlEnv

    from omniclone.train.env_cfg import tracker_env_cfg

    env = ManagerBasedRlEnv(tracker_env_cfg(str(motion), num_envs=num_envs, randomize=False), device="cpu")
    env.reset()
    action = torch.zeros(num_envs, 29)
    for _ in range(3):
        env.step(action)
    t = time.perf_counter()
    for _ in range(MJLAB_STEPS):
        env.step(action)
    rate = MJLAB_STEPS * num_envs / (time.perf_counter() - t)
    env.close()
    return rate


def rollout_env_steps_per_s(threads: int) -> float:
    sim = G1Sim(G1SimConfig(with_head=False))
    m = sim.model
    sim.reset()
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, sim.data, state0, spec)
    rng = np.random.default_rng(0)
    nstep = 4 * ROLLOUT_ENV_STEPS
    initial = np.tile(state0, (ROLLOUT_BATCH, 1))
    control = np.broadcast_to(DEFAULT_JOINT_POS, (ROLLOUT_BATCH, nstep, 29)) + 0.05 * rng.normal(size=(ROLLOUT_BATCH, nstep, 29))
    datas = [mujoco.MjData(m) for _ in range(threads)]
    rollout.rollout(m, datas, initial[:8], control[:8, :8])  # warm-up
    best = 0.0
    for _ in range(3):
        t = time.perf_counter()
        rollout.rollout(m, datas, initial, control)
        best = max(best, ROLLOUT_BATCH * ROLLOUT_ENV_STEPS / (time.perf_counter() - t))
    return best


def main() -> None:
    n = 60
    stand = MotionClip(50.0, np.tile([0.0, 0.0, DEFAULT_ROOT_HEIGHT], (n, 1)), np.tile([1.0, 0, 0, 0], (n, 1)), np.tile(DEFAULT_JOINT_POS, (n, 1)), name="stand")
    motion = save_motion(stand, Path(tempfile.mkdtemp()) / "stand.npz")
    with open(os.devnull, "w") as quiet:
        out, sys.stdout = sys.stdout, quiet
        try:
            mj = {k: mjlab_env_steps_per_s(motion, k) for k in ENV_COUNTS}
        finally:
            sys.stdout = out
    ro1, ro2 = rollout_env_steps_per_s(1), rollout_env_steps_per_s(2)
    for k, v in mj.items():
        print(f"mjlab (MuJoCo Warp, CPU), {k} envs: {v:.0f} env steps/s")
    print(f"mujoco.rollout, 1 thread: {ro1:.0f} env steps/s; 2 threads: {ro2:.0f} env steps/s ({ro2 / max(mj.values()):.0f}x mjlab's best)")
    rows = [f"| mjlab tracking env (MuJoCo Warp on the CPU), {k} envs, full env step | {v:.0f} |" for k, v in mj.items()]
    rows += [f"| `mujoco.rollout` (MuJoCo C), physics only, 1 thread | {ro1:.0f} |", f"| `mujoco.rollout` (MuJoCo C), physics only, 2 threads | {ro2:.0f} |"]
    body = (
        "| simulator | env steps/s (4 physics steps of 5 ms each) |\n|---|---|\n" + "\n".join(rows)
        + f"\n\nSame G1 model, actuators and solver settings (Newton, 10 iterations, 20 line-search), full collisions. "
        f"mujoco.rollout: {ROLLOUT_BATCH} trajectories of {ROLLOUT_ENV_STEPS} env steps, open loop around the default pose. "
        f"MuJoCo C on 2 threads steps **{ro2 / max(mj.values()):.0f}x** as many env steps as mjlab's best CPU figure here; "
        "mjlab's figure includes its managers (commands, observations, rewards), rollout's is physics alone."
    )
    write_section("mjlab_vs_rollout", "mjlab on the CPU vs bare MuJoCo C (mujoco.rollout)", body)


if __name__ == "__main__":
    main()
