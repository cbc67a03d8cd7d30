"""The sim robot at each episode start (a fall is not carried into the next episode), and the lock-step clock
(one simulated tick per observation taken, however slow the caller)."""

import time

import numpy as np
import lerobot_robot_omniclone  # noqa: F401  (installs crash-safe recording, as lerobot-record does)
import pytest

from omniclone import rotations as rot
from omniclone.collect import OmniCloneG1, OmniCloneG1Config, OmniCloneTeleop, OmniCloneTeleopConfig
from omniclone.collect.control_loop import LOCKSTEP_AHEAD
from omniclone.collect.layout import GROUPS, STATE_NAMES
from omniclone.embodiment import DEFAULT_JOINT_POS
from omniclone.motion.frame import ReferenceFrame

W0, W1 = GROUPS["waist_orientation"]
J0, J1 = GROUPS["left_leg"][0], GROUPS["right_arm"][1]


def _lying(state, command):
    """What a fall leaves: the pelvis on its side near the floor (qw 0.553 as in the issue's first row)."""
    q = rot.quat_normalize(np.array([0.553, 0.833, 0.0, 0.0]))
    z = np.zeros(3)
    return ReferenceFrame(0.0, np.array([0.4, -0.2, 0.15]), q, DEFAULT_JOINT_POS.copy(), np.zeros(29), z, z)


def _state(obs):
    return np.array([obs[k] for k in STATE_NAMES])


@pytest.mark.parametrize("mode", ["stand", "reference", "none"])
def test_each_episode_starts_standing_after_a_fall(tmp_path, mode):
    """LeRobot's record loop and dataset: episode 0 ends lying down; episode 1's first row is standing (or not, with none)."""
    from lerobot.datasets import LeRobotDataset
    from lerobot.processor import make_default_processors
    from lerobot.scripts.lerobot_record import record_loop
    from lerobot.utils.feature_utils import hw_to_dataset_features

    robot = OmniCloneG1(OmniCloneG1Config(camera="none", controller="hold", episode_reset=mode))
    teleop = OmniCloneTeleop(OmniCloneTeleopConfig())
    features = {**hw_to_dataset_features(robot.action_features, "action"), **hw_to_dataset_features(robot.observation_features, "observation")}
    dataset = LeRobotDataset.create("test/reset", 50, features, root=tmp_path / "ds", robot_type=robot.name)
    teleop.connect()
    robot.connect()
    processors = make_default_processors()
    events = {"exit_early": False, "stop_recording": False, "rerecord_episode": False}
    try:
        for episode in range(2):
            record_loop(robot=robot, events=events, fps=50, teleop_action_processor=processors[0], robot_action_processor=processors[1],
                        robot_observation_processor=processors[2], dataset=dataset, teleop=teleop, control_time_s=0.5, single_task="reset")
            if episode == 0:
                assert robot.loop.request_reset(_lying)  # the robot falls at the end of the episode
                last = _state(robot.get_observation())
                assert abs(last[W0]) < 0.6
            dataset.save_episode()
        stats = robot.stats()
    finally:
        dataset.finalize()
        robot.disconnect()
        teleop.disconnect()
    ds = LeRobotDataset("test/reset", root=tmp_path / "ds")
    first = ds.hf_dataset.filter(lambda r: r["episode_index"] == 1 and r["frame_index"] == 0)[0]["observation.state"]
    first = np.asarray(first, dtype=np.float64)
    assert stats["episode_resets"] == (3 if mode != "none" else 1)  # the fall itself, then one per saved episode
    if mode == "none":
        assert abs(first[W0]) < 0.6  # the fall is carried over, as before
        return
    assert abs(first[W0]) > 0.99  # upright pelvis in the new episode's first row
    if mode == "stand":
        np.testing.assert_allclose(first[J0:J1], DEFAULT_JOINT_POS, atol=1e-3)


def test_lockstep_takes_one_tick_per_observation_whatever_the_caller():
    robot = OmniCloneG1(OmniCloneG1Config(camera="synthetic", controller="hold", sim_clock="lockstep"))
    robot.connect()
    try:
        rng = np.random.default_rng(0)
        time.sleep(0.3)  # nobody takes observations: the simulation waits
        assert robot.loop.stats.ticks <= LOCKSTEP_AHEAD
        for _ in range(40):
            robot.get_observation()
            time.sleep(float(rng.uniform(0.0, 0.06)))  # a starved caller: up to 3 ticks late each time
        ticks, taken = robot.loop.stats.ticks, robot.samples.returned
        sim_time = robot.backend.sim.time
        stats = robot.stats()
    finally:
        robot.disconnect()
    assert taken == 40 and taken <= ticks <= taken + LOCKSTEP_AHEAD
    assert stats["observation_drops"] == stats["observations_skipped_after_pauses"] == 0 and stats["deadline_misses"] == 0
    assert sim_time == pytest.approx(0.02 * ticks, abs=1e-9)
    assert stats["sim_clock"] == "lockstep" and stats["camera_dropped"] == 0
