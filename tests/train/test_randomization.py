"""Domain randomisation: each rule on hand-made inputs, then the paper's ranges as they land in the mjlab model."""

import pytest

torch = pytest.importorskip("torch")

from omniclone.embodiment import ARMATURE, EFFORT_LIMIT, KD, KP  # noqa: E402
from omniclone.train import randomization as D  # noqa: E402


def test_delay_is_whole_substeps_within_the_range():
    torch.manual_seed(0)
    d = D.sample_delay_substeps(5000, (0.0, 0.02), 0.005)
    assert d.min().item() == 0 and d.max().item() == 4
    assert set(d.unique().tolist()) == {0, 1, 2, 3, 4}
    assert torch.all(D.sample_delay_substeps(10, (0.01, 0.01), 0.005) == 2)


def test_delayed_target_switches_after_the_delay():
    prev, cur = torch.zeros(3, 2), torch.ones(3, 2)
    delay = torch.tensor([0, 2, 4])
    applied = [D.delayed_target(prev, cur, k, delay)[:, 0].tolist() for k in range(4)]
    assert applied == [[1, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 0]]  # env 2 keeps the old target all 4 substeps


def test_action_noise_and_torques_stay_within_their_bounds():
    torch.manual_seed(1)
    scale = D.sample_noise_scale(1000, (0.0, 0.02))
    assert 0.0 <= scale.min() and scale.max() <= 0.02
    noise = D.action_noise(scale, 29)
    assert torch.all(noise.abs() <= scale[:, None] + 1e-9) and noise.abs().max() > 0.015
    limit = torch.tensor(EFFORT_LIMIT, dtype=torch.float32)
    tau = D.random_joint_torques(2000, limit, 0.02)
    assert torch.all(tau.abs() <= 0.02 * limit + 1e-6)
    assert torch.allclose(tau.abs().amax(0), 0.02 * limit, rtol=0.02)


@pytest.fixture(scope="module")
def env(stand_file):
    from mjlab.envs import ManagerBasedRlEnv

    from omniclone.train.env_cfg import tracker_env_cfg

    e = ManagerBasedRlEnv(tracker_env_cfg(str(stand_file), num_envs=32), device="cpu")
    e.reset()
    yield e
    e.close()


def test_model_fields_are_randomised_within_the_papers_ranges(env):
    m, mj = env.sim.model, env.sim.mj_model
    robot = env.scene["robot"]
    default_mass = torch.tensor(mj.body_mass, dtype=torch.float32)
    for name in D.MASS_BODIES:
        b = mj.body("robot/" + name).id
        ratio = m.body_mass[:, b] / default_mass[b]
        assert 0.9 - 1e-4 <= ratio.min() and ratio.max() <= 1.1 + 1e-4 and ratio.std() > 0.01
    torso = mj.body("robot/torso_link").id
    d = m.body_ipos[:, torso] - torch.tensor(mj.body_ipos[torso], dtype=torch.float32)
    assert d[:, 0].abs().max() <= 0.075 + 1e-5 and d[:, 1:].abs().max() <= 0.1 + 1e-5 and d[:, 0].abs().max() > 0.03
    for pattern in D.FRICTION_GEOMS.values():
        import re

        ids = [i for i in range(mj.ngeom) if re.fullmatch(pattern, mj.geom(i).name.removeprefix("robot/"))]
        f = m.geom_friction[:, ids, 0]
        assert ids and 0.3 - 1e-5 <= f.min() and f.max() <= 2.0 + 1e-5 and f.std() > 0.1
    from omniclone.embodiment import JOINT_NAMES

    trn = mj.actuator_trnid[:, 0].tolist()
    ctrl = torch.tensor([trn.index(mj.joint("robot/" + j).id) for j in JOINT_NAMES])  # actuator of each joint, SDK order
    kp = m.actuator_gainprm[:, ctrl, 0] / torch.tensor(KP, dtype=torch.float32)
    kd = -m.actuator_biasprm[:, ctrl, 2] / torch.tensor(KD, dtype=torch.float32)
    for r in (kp, kd):
        assert 0.95 - 1e-4 <= r.min() and r.max() <= 1.05 + 1e-4 and r.std() > 0.01
    arm = m.dof_armature[:, robot.indexing.joint_v_adr.long()] / torch.tensor(ARMATURE, dtype=torch.float32)
    assert 0.995 - 1e-5 <= arm.min() and arm.max() <= 1.015 + 1e-5


def test_delay_holds_the_previous_targets_in_the_first_substeps(env):
    term = env.action_manager.get_term("joint_pos")
    robot = env.scene["robot"]
    env.step(torch.zeros(env.num_envs, 29))
    term.process_actions(torch.full((env.num_envs, 29), 0.5))
    previous, new = term._previous_target.clone(), term._target.clone()
    assert torch.all((new - previous).abs().amax(-1) > 0.05)
    term.apply_actions()  # substep 0
    after = robot.data.joint_pos_target
    delayed = term.delay_substeps > 0
    assert delayed.any() and (~delayed).any()
    torch.testing.assert_close(after[delayed], previous[delayed])
    torch.testing.assert_close(after[~delayed], new[~delayed])
    # the noise: targets differ from default + scale * action by at most the env's noise scale
    clean = term._processed_actions
    assert torch.all((new - clean).abs() <= term._noise_scale[:, None] + 1e-6)


def test_torque_injection_writes_bounded_joint_torques(env):
    D.inject_joint_torques(env, None)
    dofs = env.scene["robot"].indexing.joint_v_adr.long()
    tau = env.sim.data.qfrc_applied[:, dofs]
    limit = torch.tensor(EFFORT_LIMIT, dtype=torch.float32)
    assert torch.all(tau.abs() <= 0.02 * limit + 1e-6) and tau.abs().max() > 0.5 * 0.02 * limit.max()
