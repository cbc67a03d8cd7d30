"""Sim2sim: the same actions for 2 s in mjlab's G1 tracking environment (MuJoCo Warp, CPU) and in G1Sim.

mjlab integrates in float32 (MuJoCo Warp), G1Sim in float64 (MuJoCo C), and MuJoCo Warp on the CPU is
not bit-reproducible from run to run, so the comparison has two parts:
- one-step (teacher-forced): G1Sim is put in mjlab's state before every step and must land where mjlab
  lands. This isolates the model (gains, armature, contacts, solver, timing). Measured here: median
  ~1e-7 rad, worst ~2e-3 rad at the violent contacts after the robot sags onto its knees. mjlab's
  tracking config allocates 35 contacts per world, too few for a robot on its knees and hands (MuJoCo
  Warp then drops contacts: "broadphase overflow"), so the test gives it room for 128.
- free-running: both roll out from the same start. Until the foot contacts first change (~0.3 s) they
  usually agree to ~1e-6 rad (once in a while to ~1e-2 rad, when mjlab's run differs at the first
  contact); afterwards contact events a substep apart make the open-loop fall chaotic, and
  over 2 s the runs end 0.02-0.15 rad and 0.2-4 cm apart (varying run to run).
Tolerances: one-step median < 1e-5 rad, 80th percentile < 1e-4 rad (up to ~12 of 100 steps at contact
changes differ by ~1e-3 rad, varying run to run even with mjlab's solver warm start copied) and max < 5e-2 rad (the worst step
reaches ~1e-2 rad in about one run in three: a contact that activates in float32 and not in float64);
free-running < 5e-2 rad over the first 0.25 s, and < 0.3 rad / 8 cm over 2 s.
"""

import mujoco
import numpy as np
import pytest

from omniclone.embodiment import ACTION_SCALE, DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT, JOINT_NAMES
from omniclone.motion import MotionClip, save_motion
from omniclone.sim import G1Sim, G1SimConfig

STEPS = 100  # 2 s at 50 Hz


@pytest.mark.slow
def test_same_actions_same_trajectory_in_mjlab_and_g1sim(tmp_path):
    torch = pytest.importorskip("torch")
    from mjlab.envs import ManagerBasedRlEnv
    from mjlab.tasks.tracking.config.g1.env_cfgs import unitree_g1_flat_tracking_env_cfg

    T = 200
    stand = MotionClip(
        50.0,
        np.tile([0.0, 0.0, DEFAULT_ROOT_HEIGHT], (T, 1)),
        np.tile([1.0, 0.0, 0.0, 0.0], (T, 1)),
        np.tile(DEFAULT_JOINT_POS, (T, 1)),
        name="stand",
    )
    motion = save_motion(stand, tmp_path / "stand.mjlab.npz")
    cfg = unitree_g1_flat_tracking_env_cfg(play=True)
    cfg.commands["motion"].motion_file = str(motion)
    cfg.scene.num_envs = 1
    cfg.sim.nconmax, cfg.sim.njmax = 128, 600  # no dropped contacts once the robot is down
    cfg.events = {}  # no pushes, no randomised friction or CoM, no encoder bias
    cfg.terminations = {k: v for k, v in cfg.terminations.items() if k == "time_out"}
    rng = np.random.default_rng(0)
    t = np.arange(STEPS) * 0.02
    actions = 0.3 * np.sin(2 * np.pi * 0.7 * t[:, None] + rng.uniform(0, 2 * np.pi, 29)[None])

    env = ManagerBasedRlEnv(cfg, device="cpu")
    try:
        env.reset()
        assert tuple(env.action_manager.get_term("joint_pos").target_names) == JOINT_NAMES
        qpos = [env.sim.data.qpos[0].cpu().numpy().astype(np.float64)]
        qvel = [env.sim.data.qvel[0].cpu().numpy().astype(np.float64)]
        warm = [env.sim.data.qacc_warmstart[0].cpu().numpy().astype(np.float64)]
        for k in range(STEPS):
            env.step(torch.tensor(actions[k : k + 1], dtype=torch.float32))
            qpos.append(env.sim.data.qpos[0].cpu().numpy().astype(np.float64))
            qvel.append(env.sim.data.qvel[0].cpu().numpy().astype(np.float64))
            warm.append(env.sim.data.qacc_warmstart[0].cpu().numpy().astype(np.float64))
    finally:
        env.close()
    qpos, qvel = np.array(qpos), np.array(qvel)
    targets = DEFAULT_JOINT_POS + ACTION_SCALE * actions

    sim = G1Sim(G1SimConfig(with_head=False))
    one_step = np.zeros(STEPS)
    for k in range(STEPS):
        sim.data.qpos[:], sim.data.qvel[:] = qpos[k], qvel[k]
        mujoco.mj_forward(sim.model, sim.data)
        sim.data.qacc_warmstart[:] = warm[k]  # the solver starts where mjlab's did
        sim.step(targets[k])
        one_step[k] = np.abs(sim.data.qpos[7:] - qpos[k + 1, 7:]).max()

    sim.data.qpos[:], sim.data.qvel[:] = qpos[0], qvel[0]
    mujoco.mj_forward(sim.model, sim.data)
    free = [sim.data.qpos.copy()]
    for k in range(STEPS):
        sim.step(targets[k])
        free.append(sim.data.qpos.copy())
    free = np.array(free)
    joint_err = np.abs(free[1:, 7:] - qpos[1:, 7:]).max(axis=1)
    root_err = np.linalg.norm(free[1:, :3] - qpos[1:, :3], axis=1)
    print(
        f"sim2sim one-step: median {np.median(one_step):.1e} rad, p90 {np.percentile(one_step, 90):.1e} rad, max {one_step.max():.1e} rad; free-running: "
        f"{joint_err[:12].max():.1e} rad over 0.25 s, {joint_err.max():.3f} rad and pelvis {100 * root_err.max():.2f} cm over 2 s"
    )
    assert np.median(one_step) < 1e-5
    # Steps at a contact change can differ by ~1e-3 rad: MuJoCo Warp's contact order varies from run to run
    # (seen: 0 to 12 such steps of 100). Four in five steps must agree to 1e-4 rad.
    assert np.percentile(one_step, 80) < 1e-4
    assert one_step.max() < 5e-2
    assert joint_err[:12].max() < 5e-2
    assert joint_err.max() < 0.3
    assert root_err.max() < 0.08
