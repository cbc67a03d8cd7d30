"""The MuJoCo C training back-end: the same observations as mjlab and G1Sim, batched TWIST2, DAgger runs and resumes."""

import json

import mujoco
import numpy as np
import pytest

from omniclone.controller.observations import build_observation, layout_for, observation_from_state, student_layout
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS
from omniclone.motion import load_motion
from omniclone.sim import G1Sim, G1SimConfig
from omniclone.train.mujoco_env import MujocoEnvConfig, MujocoTrackingEnv

torch = pytest.importorskip("torch")


@pytest.fixture(scope="module")
def twist2_file(shared_data):
    path = shared_data / "baselines" / "twist2_1017_20k.onnx"
    if not path.is_file():
        pytest.skip(f"TWIST2 is not in {path.parent}")
    return path


@pytest.fixture(scope="module")
def walk_clip(walk_file):
    return load_motion(walk_file, fps=50.0)


def _env(clips, n=2, actuation=None, **kw):
    from omniclone.embodiment.actuation import MJLAB_ACTUATION

    return MujocoTrackingEnv(clips, MujocoEnvConfig(num_envs=n, threads=2, randomize=False, **kw), actuation=actuation or MJLAB_ACTUATION)


def _start_every_env_at(env, clip, k: int):
    """Put every env of `env` on frame k of its one clip (no reset noise); returns that frame."""
    env.clip[:] = 0
    env.frame[:] = k
    frame = clip.frame(k, with_bodies=False)
    for i in range(env.num_envs):
        env.sims[i].reset(frame)
        env._read(i)
    return frame


def test_env_physics_and_observations_equal_g1sim(walk_clip):
    env = _env([walk_clip], n=2)
    frame = _start_every_env_at(env, walk_clip, 10)
    sim = G1Sim(G1SimConfig(with_head=False))
    state = sim.reset(frame)
    gen = np.random.default_rng(0)
    last = np.zeros((2, 29))
    for k in range(6):
        reference = [walk_clip.frame(min(10 + k + o, walk_clip.num_frames - 1)) for o in range(9)]
        ours = build_observation(student_layout(drift=True), env.robot_inputs(), env.reference_window(), last)[0]
        np.testing.assert_allclose(ours, observation_from_state(student_layout(drift=True), state, reference, last[0]), atol=1e-6)
        a = 0.3 * gen.standard_normal(29)
        env.step(np.stack([a, a]))
        sim.step(env.actuation.targets(a))
        state = sim.state()
        last[:] = a
    np.testing.assert_allclose(env.qpos[0], sim.data.qpos, atol=1e-9)
    np.testing.assert_allclose(env.qpos[0], env.qpos[1], atol=1e-12)
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["student", "teacher"])
def test_env_observation_equals_the_mjlab_env_in_the_same_state(walk_file, kind):
    from mjlab.envs import ManagerBasedRlEnv

    from omniclone.train.env_cfg import tracker_env_cfg

    cfg = tracker_env_cfg(str(walk_file), num_envs=1, randomize=False)
    menv = ManagerBasedRlEnv(cfg, device="cpu")
    menv.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(12):
        obs, *_ = menv.step(0.3 * torch.randn(1, 29, generator=gen))
    cmd = menv.command_manager.get_term("motion")
    clip_id = int(cmd.env_clip[0])
    clip = cmd.library.entries[clip_id].clip.transformed(menv.scene.env_origins[0].cpu().numpy().astype(np.float64))
    env = _env([clip], n=1)
    env.clip[0], env.frame[0] = 0, int(cmd.time_steps[0] - cmd.motion.clip_start[clip_id])
    d = env.sims[0].data
    d.qpos[:] = menv.sim.data.qpos[0].cpu().numpy()
    d.qvel[:] = menv.sim.data.qvel[0].cpu().numpy()
    mujoco.mj_forward(env.sims[0].model, d)
    env._read(0)
    last = menv.action_manager.action[0].numpy().astype(np.float64)[None]
    ours = build_observation(layout_for(kind), env.robot_inputs(), env.reference_window(), last)[0]
    theirs = obs[kind][0].numpy()
    assert np.abs(theirs).max() > 0.1
    np.testing.assert_allclose(ours, theirs, atol=2e-4, rtol=1e-4)
    env.close()
    menv.close()


def test_env_terminates_a_fall_and_resets_onto_the_reference(walk_clip):
    env = _env([walk_clip], n=2)
    d = env.sims[1].data
    d.qpos[2] = 0.2  # env 1 lies on the floor
    mujoco.mj_forward(env.sims[1].model, d)
    result = env.step(np.zeros((2, 29)))
    assert result.fell.tolist() == [False, True] and result.done[1] and not result.done[0]
    assert result.mpjpe[1] > 0.3 > result.mpjpe[0]
    assert env.steps[1] == 0 and env.qpos[1, 2] > 0.6  # reset onto a reference frame
    env.close()


def test_randomised_envs_differ_and_stay_within_the_papers_ranges(walk_clip):
    from omniclone.train import randomization_rules as dr

    env = MujocoTrackingEnv([walk_clip], MujocoEnvConfig(num_envs=3, threads=1, randomize=True, seed=3))
    m0, m1, nominal = env.sims[0].model, env.sims[1].model, env._nominal
    torso = nominal.body("torso_link").id
    assert m0.body_mass[torso] != m1.body_mass[torso]
    ratio = np.array([s.model.body_mass[torso] / nominal.body_mass[torso] for s in env.sims])
    assert np.all((ratio >= dr.MASS_SCALE[0]) & (ratio <= dr.MASS_SCALE[1]))
    kp = np.array([s.model.actuator_gainprm[env._jc, 0] / env.actuation.kp for s in env.sims])
    assert np.all((kp >= dr.PD_GAIN_SCALE[0]) & (kp <= dr.PD_GAIN_SCALE[1])) and kp.std() > 0
    assert set(env.delay.tolist()) <= set(range(env.actuation.decimation))
    env.close()


def test_batched_twist2_equals_the_controller(twist2_file, walk_clip):
    from omniclone.controller.twist2 import Twist2Controller
    from omniclone.train.teachers import Twist2Teacher

    env = _env([walk_clip], n=2, actuation=Twist2Controller.actuation)
    single = Twist2Controller(twist2_file, drift_correction=3.0)
    teacher = Twist2Teacher(twist2_file, batch=2, drift=3.0)
    sim = G1Sim(G1SimConfig(with_head=False, actuation=single.actuation))
    frame = _start_every_env_at(env, walk_clip, 5)
    state = sim.reset(frame)
    single.reset(state, [frame])
    for k in range(5):
        batched = teacher.act(env)
        ref = [walk_clip.frame(5 + k + o, with_bodies=False) for o in range(2)]
        one = single.act(state, ref).raw_action
        np.testing.assert_allclose(batched[0], one, atol=2e-5)
        np.testing.assert_allclose(batched[1], one, atol=2e-5)
        env.step(batched)
        teacher.applied(batched)
        sim.step(single.actuation.targets(one))
        state = sim.state()


def test_drift_correction_steers_back_to_the_reference():
    from omniclone.controller.twist2 import DRIFT_SPEED_LIMIT, drift_corrected_mimic

    mimic = np.zeros((1, 35))
    ref_pos, robot_pos = np.array([[1.0, 0.0, 0.79]]), np.array([[0.0, 0.0, 0.79]])
    yaw90 = np.array([[np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]])
    ident = np.array([[1.0, 0, 0, 0]])
    out = drift_corrected_mimic(mimic, ref_pos, ident, np.zeros((1, 3)), robot_pos, ident, gain=0.3)
    np.testing.assert_allclose(out[0, :2], [0.3, 0.0])  # 1 m behind: 0.3 m/s forward
    out = drift_corrected_mimic(mimic, ref_pos, ident, np.zeros((1, 3)), robot_pos, yaw90, gain=3.0)
    np.testing.assert_allclose(out[0, :2], [0.0, -DRIFT_SPEED_LIMIT], atol=1e-12)  # robot faces +y: the reference is to its right, speed capped
    assert out[0, 5] < 0  # and it turns back towards the reference heading


def test_the_speed_feed_forward_scales_the_velocity_twist2_is_shown():
    from omniclone.controller.twist2 import reference_mimic

    yaw90 = np.array([[np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]])
    ref = (np.array([[0.2, 0.0, 0.79]]), yaw90, np.array([[0.0, 1.2, 0.0]]), np.zeros((1, 3)), np.zeros((1, 29)))
    robot = (np.array([[0.0, 0.0, 0.79]]), yaw90)
    plain, fast = reference_mimic(*ref, *robot), reference_mimic(*ref, *robot, speed=1.3)
    np.testing.assert_allclose(plain[0, :2], [1.2, 0.0], atol=1e-12)  # 1.2 m/s along the reference's heading (+y)
    np.testing.assert_allclose(fast[0, :2], [1.56, 0.0], atol=1e-12)
    np.testing.assert_array_equal(fast[0, 2:], plain[0, 2:])
    # With drift correction the scaled velocity is what the correction adds to: 0.2 m to the robot's right at 3/s
    corrected = reference_mimic(*ref, *robot, drift=3.0, speed=1.3)
    np.testing.assert_allclose(corrected[0, :2], [1.56, -0.6], atol=1e-12)


def test_drift_token_is_the_reference_root_seen_from_the_robot():
    from omniclone.controller.observations import RobotInputs, ReferenceWindow, drift_token

    yaw90 = np.array([[np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]])
    robot = RobotInputs(joint_pos=np.zeros((1, 29)), joint_vel=np.zeros((1, 29)), root_quat=yaw90, root_ang_vel_b=np.zeros((1, 3)),
                        root_pos=np.array([[0.0, 0.0, 0.7]]))
    z = np.zeros((1, 1, 3))
    ref = ReferenceWindow(joint_pos=np.zeros((1, 1, 29)), joint_vel=np.zeros((1, 1, 29)), root_pos=np.array([[[1.0, 0.0, 0.8]]]),
                          root_quat=np.array([[[1.0, 0, 0, 0]]]), root_lin_vel=z, body_pos=np.zeros((1, 1, 14, 3)),
                          body_quat=np.zeros((1, 1, 14, 4)), body_lin_vel=np.zeros((1, 14, 3)), body_ang_vel=np.zeros((1, 14, 3)))
    np.testing.assert_allclose(drift_token(robot, ref)[0], [0.0, -1.0, 0.1, -1.0, 0.0], atol=1e-12)
    t = drift_token(RobotInputs(**{k: torch.tensor(v) if isinstance(v, np.ndarray) else v for k, v in vars(robot).items()}),
                    ReferenceWindow(**{k: torch.tensor(v) for k, v in vars(ref).items()}))
    np.testing.assert_allclose(t.numpy(), drift_token(robot, ref), atol=1e-12)


def test_teacher_specs_are_checked(tmp_path):
    from omniclone.train.teachers import parse_teacher_spec

    f = tmp_path / "t.onnx"
    f.write_bytes(b"")
    assert parse_teacher_spec(f"twist2:{f}?drift=3") == ("twist2", f, {"drift": 3})
    assert parse_teacher_spec(f"twist2:{f}?drift=3&speed=1.3") == ("twist2", f, {"drift": 3, "speed": 1.3})
    assert parse_teacher_spec(str(f)) == ("tracker", f, {})
    with pytest.raises(ValueError, match="unknown option"):
        parse_teacher_spec(f"twist2:{f}?gain=3")
    with pytest.raises(ValueError, match="expected twist2:FILE"):
        parse_teacher_spec(f"holosoma:{f}")
    with pytest.raises(ValueError, match="no such file"):
        parse_teacher_spec(f"twist2:{tmp_path / 'missing.onnx'}")
    with pytest.raises(ValueError, match="no such file"):
        parse_teacher_spec(str(tmp_path / "model_9.pt"))


def test_dagger_from_twist2_runs_resumes_and_exports_in_the_teachers_actuation(twist2_file, walk_clip, tmp_path):
    from omniclone.controller.export import read_metadata
    from omniclone.controller.tracker import TrackerController
    from omniclone.controller.twist2 import TWIST2_ACTUATION
    from omniclone.train.distill import DistillConfig, distill

    cfg = DistillConfig(motion="walk", teacher=f"twist2:{twist2_file}?drift=3", run_dir=str(tmp_path / "run"), iterations=3, num_envs=4,
                        steps_per_env=4, batch_size=32, updates_per_iteration=2, save_interval=3, buffer_samples=1000, d_model=32,
                        ffn_dim=64, head_dims=(64,), beta_iterations=2)
    distill(cfg, [walk_clip], progress=False)
    cfg.iterations = 5
    path = distill(cfg, [walk_clip], resume=True, progress=False)
    records = [json.loads(line) for line in (tmp_path / "run" / "progress.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in records] == [1, 2, 3, 4, 5]
    assert records[-1]["samples"] == 5 * 4 * 4 and records[0]["beta"] == 1.0 and records[-1]["beta"] == 0.0
    assert all(np.isfinite(r["loss"]) for r in records)
    meta = read_metadata(path)
    assert meta["training"]["iterations"] == 5 and meta["training"]["samples"] == 80 and "twist2" in meta["training"]["teacher"]
    controller = TrackerController(path)
    assert controller.actuation.same_as(TWIST2_ACTUATION) and controller.layout.tokens[-1] == ("drift", 5)
    sim = G1Sim(G1SimConfig(with_head=False, actuation=controller.actuation))
    state = sim.reset(walk_clip.frame(0))
    action = controller.act(state, [walk_clip.frame(k) for k in range(9)])
    assert np.all(np.isfinite(action.joint_targets)) and not np.allclose(action.joint_targets, DEFAULT_JOINT_POS)


def test_train_tracker_cli_refuses_ppo_on_the_mujoco_backend(walk_file, capsys):
    from omniclone.cli import main

    assert main(["train-tracker", "--backend", "mujoco", "--stage", "teacher", "--recipe", str(walk_file)]) == 2
    err = capsys.readouterr().err
    assert "PPO for a privileged teacher runs on --backend mjlab" in err and err.count("\n") == 1
