"""The reward on the MuJoCo C back-end: the weights table of train.env_cfg, the feeds of train.mdp, computed from the env's arrays."""

import mujoco
import numpy as np
import pytest

from omniclone.embodiment.actuation import MJLAB_ACTUATION
from omniclone.embodiment.bodies import TRACKED_BODIES
from omniclone.motion import load_motion
from omniclone.rotations import quat_apply, quat_mul, yaw_to_quat
from omniclone.train.mujoco_env import MujocoEnvConfig, MujocoTrackingEnv
from omniclone.train.mujoco_rewards import FEEDS, RewardInputs, inputs_of, reward_table, weighted_terms

torch = pytest.importorskip("torch")
pytest.importorskip("mjlab")

TRACKING = ("torso_position", "torso_orientation", "body_linear_velocity", "body_angular_velocity", "body_position",
            "body_orientation", "ee_position", "ee_orientation", "ee_linear_velocity", "ee_angular_velocity")


@pytest.fixture(scope="module")
def walk_clip(walk_file):
    return load_motion(walk_file, fps=50.0)


def _inputs_on_reference(clip, k: int, batch: int = 3) -> RewardInputs:
    """A robot exactly on frame k of `clip` (tracked bodies), joints inside their range, the same action twice."""
    from omniclone.embodiment.bodies import TRACKED_BODY_INDICES as idx

    rep = lambda a: np.repeat(a[None], batch, axis=0).astype(np.float64)  # noqa: E731
    pos, quat = rep(clip.body_pos[k, idx]), rep(clip.body_quat[k, idx])
    lin, ang = rep(clip.body_lin_vel[k, idx]), rep(clip.body_ang_vel[k, idx])
    joints = rep(clip.joint_pos[k])
    zeros = np.zeros((batch, 29))
    return RewardInputs(pos, quat, lin, ang, pos.copy(), quat.copy(), lin.copy(), ang.copy(), action=zeros, previous_action=zeros.copy(),
                        targets=joints.copy(), joint_pos=joints, joint_vel=zeros.copy(), joint_acc=zeros.copy(),
                        first_contact=np.zeros((batch, 2), dtype=bool), last_air_time=np.zeros((batch, 2)))


def test_every_reward_term_of_the_task_has_a_mujoco_feed():
    from omniclone.train.env_cfg import REWARD_TERMS

    table = reward_table()
    assert set(table) == set(REWARD_TERMS) == set(FEEDS)
    assert table["action_rate"][0] == REWARD_TERMS["action_rate"][1] < 0 and table["body_position"][1] == {"std": 0.3}


def test_a_robot_on_its_reference_scores_every_tracking_weight_and_no_penalty(walk_clip):
    x = _inputs_on_reference(walk_clip, 40)
    terms = weighted_terms(x, dt=0.02)
    table = reward_table()
    for name in TRACKING:
        np.testing.assert_allclose(terms[name], table[name][0] * 0.02, rtol=1e-6)
    for name in set(terms) - set(TRACKING):
        np.testing.assert_allclose(terms[name], 0.0, atol=1e-12)


def test_relative_terms_ignore_where_the_robot_stands_and_faces_but_not_its_posture(walk_clip):
    x = _inputs_on_reference(walk_clip, 40)
    turn = yaw_to_quat(np.full((3, len(TRACKED_BODIES)), 0.7))
    shift = np.array([0.8, -0.5, 0.0])
    x.body_pos = quat_apply(turn, x.body_pos) + shift  # the whole robot moved and turned about the world origin
    x.body_quat = quat_mul(turn, x.body_quat)
    terms, table = weighted_terms(x, dt=1.0), reward_table()
    for name in ("body_position", "body_orientation", "ee_position", "ee_orientation"):
        np.testing.assert_allclose(terms[name], table[name][0], rtol=1e-6)
    assert np.all(terms["torso_position"] < 0.5 * table["torso_position"][0])
    assert np.all(terms["torso_orientation"] < 0.5 * table["torso_orientation"][0])
    x.body_pos[:, TRACKED_BODIES.index("left_wrist_yaw_link")] += [0.0, 0.0, 0.3]  # a hand 30 cm too high
    bent = weighted_terms(x, dt=1.0)
    assert np.all(bent["ee_position"] < 0.8 * table["ee_position"][0]) and np.all(bent["body_position"] < table["body_position"][0])


def test_penalties_grow_with_what_they_penalise(walk_clip):
    x = _inputs_on_reference(walk_clip, 40)
    x.action = np.full((3, 29), 0.2)
    x.joint_vel[:, 3] = 100.0
    x.first_contact[:, 0] = True
    x.last_air_time[:, 0] = [0.0, 0.01, 0.2]  # no flight recorded, a 10 ms flight (chatter), a real step
    t = weighted_terms(x, dt=1.0)
    table = reward_table()
    np.testing.assert_allclose(t["action_rate"], table["action_rate"][0] * 0.04, rtol=1e-6)
    assert np.all(t["joint_velocity_limits"] < 0)
    np.testing.assert_allclose(t["contact_air_time"], [0.0, table["contact_air_time"][0] * 0.04, 0.0], atol=1e-9)


def test_env_rewards_a_held_stand_and_tracks_foot_contacts(walk_clip):
    env = MujocoTrackingEnv([walk_clip], MujocoEnvConfig(num_envs=2, threads=2, randomize=False, rewards=True), actuation=MJLAB_ACTUATION)
    env.frame[:] = 0
    for i in range(2):
        env.sims[i].reset(walk_clip.frame(0, with_bodies=False))
        env._read(i)
    result = env.step(np.zeros((2, 29)))
    assert result.reward is not None and np.all(np.isfinite(result.reward)) and set(result.terms) == set(FEEDS)
    np.testing.assert_allclose(result.reward, np.sum(list(result.terms.values()), axis=0))
    assert np.all(result.reward > 0) and env.foot_contact.all()  # standing at the clip start: both feet down
    d = env.sims[0].data
    d.qpos[2] += 0.15  # lift the robot: both feet fly, then land
    mujoco.mj_forward(env.sims[0].model, d)
    flights = np.zeros(2)  # the longest flight that ended in a touch-down, per foot (a landing may bounce)
    for _ in range(15):
        env.step(np.zeros((2, 29)))
        flights = np.where(env.first_contact[0], np.maximum(flights, env.last_air_time[0]), flights)
    assert np.all(flights > 0.1)  # a 15 cm drop lasts about 0.17 s
    env.close()


@pytest.mark.slow
def test_feeds_equal_the_mjlab_reward_terms_in_the_same_state(walk_file):
    """mjlab's own term functions and our feeds, on mjlab's state and reference of one instant."""
    from mjlab.envs import ManagerBasedRlEnv

    from omniclone.train.env_cfg import tracker_env_cfg

    cfg = tracker_env_cfg(str(walk_file), num_envs=2, randomize=False)
    menv = ManagerBasedRlEnv(cfg, device="cpu")
    menv.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(15):
        menv.step(0.3 * torch.randn(2, 29, generator=gen))
    cmd = menv.command_manager.get_term("motion")
    robot = menv.scene["robot"].data
    sensor = menv.scene[cfg.scene.sensors[0].name]
    n = lambda t: t.detach().cpu().numpy().astype(np.float64)  # noqa: E731
    x = RewardInputs(
        body_pos=n(cmd.robot_body_pos_w), body_quat=n(cmd.robot_body_quat_w), body_lin_vel=n(cmd.robot_body_lin_vel_w),
        body_ang_vel=n(cmd.robot_body_ang_vel_w), ref_body_pos=n(cmd.body_pos_w), ref_body_quat=n(cmd.body_quat_w),
        ref_body_lin_vel=n(cmd.body_lin_vel_w), ref_body_ang_vel=n(cmd.body_ang_vel_w), action=n(menv.action_manager.action),
        previous_action=n(menv.action_manager.prev_action), targets=n(menv.action_manager.get_term("joint_pos")._processed_actions),
        joint_pos=n(robot.joint_pos), joint_vel=n(robot.joint_vel), joint_acc=n(robot.joint_acc),
        first_contact=sensor.compute_first_contact(menv.step_dt).cpu().numpy(), last_air_time=n(sensor.data.last_air_time),
    )
    ours = weighted_terms(x, dt=1.0)
    for name, term in cfg.rewards.items():
        theirs = n(term.func(menv, **term.params)) * term.weight
        np.testing.assert_allclose(ours[name], theirs, rtol=2e-4, atol=1e-6, err_msg=name)
    assert any(np.abs(ours[name]).max() > 0.05 for name in TRACKING)
    menv.close()
