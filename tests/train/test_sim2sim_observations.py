"""Sim2sim of the observation pipeline: the mjlab training env and G1Sim + TrackerController see the same numbers.

The env is stepped with random actions into a non-trivial state; G1Sim is put in exactly that
state (qpos, qvel) and given the same reference window. The observation builders are one
implementation, so the observations agree to float32 rounding and an exported policy returns
the same actions in both.
"""

import mujoco
import numpy as np
import pytest

torch = pytest.importorskip("torch")


@pytest.fixture(scope="module")
def env_after_steps(walk_file):
    from mjlab.envs import ManagerBasedRlEnv

    from omniclone.train.env_cfg import tracker_env_cfg

    cfg = tracker_env_cfg(str(walk_file), num_envs=2, randomize=False)
    env = ManagerBasedRlEnv(cfg, device="cpu")
    env.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(12):
        obs, *_ = env.step(0.3 * torch.randn(2, 29, generator=gen))
    yield env, obs
    env.close()


def _g1sim_state_and_reference(env):
    from omniclone.sim import G1Sim, G1SimConfig

    cmd = env.command_manager.get_term("motion")
    sim = G1Sim(G1SimConfig(with_head=False))
    sim.data.qpos[:] = env.sim.data.qpos[0].cpu().numpy()
    sim.data.qvel[:] = env.sim.data.qvel[0].cpu().numpy()
    mujoco.mj_forward(sim.model, sim.data)
    state = sim.state()
    clip_id = int(cmd.env_clip[0])
    origin = env.scene.env_origins[0].cpu().numpy().astype(np.float64)  # mjlab lays envs out on a grid
    clip = cmd.library.entries[clip_id].clip.transformed(origin)
    t = int(cmd.time_steps[0] - cmd.motion.clip_start[clip_id])
    horizon = int(max(cmd.cfg.future_offsets))
    reference = [clip.frame(min(t + k, clip.num_frames - 1)) for k in range(horizon + 1)]
    return state, reference, env.action_manager.action[0].numpy().astype(np.float64)


@pytest.mark.parametrize("kind", ["student", "teacher"])
def test_observation_in_g1sim_equals_the_training_env(env_after_steps, kind):
    from omniclone.controller.observations import layout_for, observation_from_state

    env, obs = env_after_steps
    state, reference, last_action = _g1sim_state_and_reference(env)
    layout = layout_for(kind)
    ours = observation_from_state(layout, state, reference, last_action)
    theirs = obs[kind][0].numpy()
    assert ours.shape == theirs.shape == (layout.size,)
    assert np.abs(theirs).max() > 0.1  # a real state, not zeros
    np.testing.assert_allclose(ours, theirs, atol=2e-4, rtol=1e-4)


def test_exported_policy_gives_the_same_actions_in_g1sim_as_in_mjlab(env_after_steps, tmp_path):
    from rsl_rl.models import MLPModel  # noqa: F401  (rsl_rl present)
    from tensordict import TensorDict

    from omniclone.controller.export import export_policy_onnx, policy_metadata
    from omniclone.controller.models import TransformerModel
    from omniclone.controller.observations import student_layout
    from omniclone.controller.tracker import TrackerController
    from omniclone.controller.models import STUDENT_SPEC

    env, obs = env_after_steps
    layout = student_layout()
    td = TensorDict({"student": obs["student"]}, batch_size=[2])
    torch.manual_seed(1)
    model = TransformerModel(td, {"student": ["student"]}, "student", 29, token_sizes=layout.token_sizes, d_model=STUDENT_SPEC.d_model,
                             ffn_dim=STUDENT_SPEC.ffn_dim, num_layers=STUDENT_SPEC.num_layers, obs_normalization=True)
    model.update_normalization(td)  # non-trivial normaliser statistics
    model.eval()
    with torch.no_grad():
        mjlab_action = model(td)[0].numpy()
    path = export_policy_onnx(model, tmp_path / "student.onnx", policy_metadata(layout, "transformer"))
    controller = TrackerController(path)
    state, reference, last_action = _g1sim_state_and_reference(env)
    controller.reset(state, reference)
    controller._last_action = last_action  # the env's previous action
    action = controller.act(state, reference)
    assert np.abs(mjlab_action).max() > 1e-3
    np.testing.assert_allclose(action.raw_action, mjlab_action, atol=5e-4)
