"""Sim2sim: the same actions for 2 s in mjlab's G1 tracking environment (MuJoCo Warp, CPU) and in G1Sim.

Both start from the state mjlab resets to. mjlab integrates in float32 (MuJoCo Warp), G1Sim in float64
(MuJoCo C), so bit equality is not expected. Measured here: joint angles agree to ~1e-6 rad until the
foot contacts first change (~0.3 s), where a contact appearing one substep apart shifts them by ~4e-3 rad;
over the full 2 s (the robot sags onto its knees under these open-loop actions) the largest joint
difference is ~0.05 rad and the pelvis ~0.5 cm. Tolerances: 1e-4 rad over the first 0.25 s,
0.1 rad and 3 cm over 2 s.
"""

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
    cfg.events = {}  # no pushes, no randomised friction or CoM, no encoder bias
    cfg.terminations = {k: v for k, v in cfg.terminations.items() if k == "time_out"}
    env = ManagerBasedRlEnv(cfg, device="cpu")
    try:
        env.reset()
        term = env.action_manager.get_term("joint_pos")
        assert tuple(term.target_names) == JOINT_NAMES
        sim = G1Sim(G1SimConfig(with_head=False))
        sim.data.qpos[:] = env.sim.data.qpos[0].cpu().numpy()
        sim.data.qvel[:] = env.sim.data.qvel[0].cpu().numpy()

        rng = np.random.default_rng(0)
        t = np.arange(STEPS) * 0.02
        actions = 0.3 * np.sin(2 * np.pi * 0.7 * t[:, None] + rng.uniform(0, 2 * np.pi, 29)[None])
        ours, theirs = [], []
        for k in range(STEPS):
            env.step(torch.tensor(actions[k : k + 1], dtype=torch.float32))
            sim.step(DEFAULT_JOINT_POS + ACTION_SCALE * actions[k])
            theirs.append(env.sim.data.qpos[0].cpu().numpy().astype(np.float64))
            ours.append(sim.data.qpos.copy())
    finally:
        env.close()
    ours, theirs = np.array(ours), np.array(theirs)
    joint_err = np.abs(ours[:, 7:] - theirs[:, 7:]).max(axis=1)
    root_err = np.linalg.norm(ours[:, :3] - theirs[:, :3], axis=1)
    np.set_printoptions(precision=4)
    print("joint error every 0.1 s:", joint_err[4::5])
    print(f"sim2sim: joint error max {joint_err[:12].max():.2e} rad over 0.25 s, {joint_err.max():.3f} rad over 2 s; "
          f"pelvis {root_err.max() * 100:.2f} cm")
    assert joint_err[:12].max() < 1e-4
    assert joint_err.max() < 0.1
    assert root_err.max() < 0.03
