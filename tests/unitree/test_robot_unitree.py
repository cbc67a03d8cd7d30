"""`omniclone_g1` with `--robot.backend=unitree` against the DDS simulation bridge on `lo`: the LeRobot robot
drives a (simulated) G1 through Unitree's topics exactly as it drives the embedded `sim` back-end."""

import time

import numpy as np
import lerobot_robot_omniclone  # noqa: F401  (installs crash-safe recording, as lerobot-record does)
import pytest

from omniclone.collect import OmniCloneG1, OmniCloneG1Config
from omniclone.runtime.backend import BackendError
from omniclone.collect.layout import default_command
from omniclone.embodiment import DEFAULT_JOINT_POS
from omniclone.unitree.bridge import BridgeConfig, SimBridge
from omniclone.unitree.config import UnitreeBackendConfig

pytestmark = pytest.mark.realtime  # wall-clock timing of a loop: runs alone, after the parallel part


def _config(domain_id: int, **unitree) -> OmniCloneG1Config:
    return OmniCloneG1Config(
        backend="unitree",
        controller="joint_replay",
        camera="none",
        unitree=UnitreeBackendConfig(interface="lo", dds_domain_id=domain_id, **unitree),
    )


def test_lerobot_robot_tracks_commands_over_dds_and_damps_on_disconnect(domain_id):
    bridge = SimBridge(BridgeConfig(domain_id=domain_id, gantry=True, record=True)).start()
    robot = OmniCloneG1(_config(domain_id, startup_s=0.5, connect_timeout_s=5.0))
    try:
        robot.connect()
        assert robot.backend.phase in ("hold", "track")
        command = default_command()
        command.joint_pos = DEFAULT_JOINT_POS.copy()
        command.joint_pos[18] += 0.4  # left elbow, then the right one
        command.joint_pos[25] += 0.4
        t_end = time.perf_counter() + 1.5
        while time.perf_counter() < t_end:
            robot.send_action(command.to_dict())
            time.sleep(0.02)
        obs = robot.get_observation()
        assert obs["left_elbow_joint.pos"] == pytest.approx(command.joint_pos[18], abs=0.1)
        assert obs["right_elbow_joint.pos"] == pytest.approx(command.joint_pos[25], abs=0.1)
        assert robot.backend.stats()["unitree_bad_crc"] == 0
    finally:
        robot.disconnect()
        time.sleep(0.25)
        bridge.stop()
    assert robot.backend.damp_reason == "stop"
    assert bridge.mode == "damping"
    assert np.all(bridge.log.kp[-1] == 0)


def test_no_robot_on_the_interface_is_a_backend_error(domain_id):
    robot = OmniCloneG1(_config(domain_id, connect_timeout_s=0.5))
    with pytest.raises(BackendError, match="unitree back-end on 'lo'"):
        robot.connect()


@pytest.mark.parametrize("fault", ["frozen", "killed"])
def test_a_lost_link_discards_the_episode_and_stops_recording(domain_id, tmp_path, fault):
    """LeRobot's record loop on the unitree back-end: the bridge freezes for 1 s (as under SIGSTOP) or dies mid-episode.
    The robot damps, the episode in progress is not saved, and recording stops with the fault (the CLI exits non-zero)."""
    import threading

    from lerobot.datasets import LeRobotDataset
    from lerobot.processor import make_default_processors
    from lerobot.scripts.lerobot_record import record_loop
    from lerobot.utils.feature_utils import hw_to_dataset_features

    from omniclone.collect import OmniCloneTeleop, OmniCloneTeleopConfig

    bridge = SimBridge(BridgeConfig(domain_id=domain_id, gantry=True)).start()
    robot = OmniCloneG1(_config(domain_id, startup_s=0.5, connect_timeout_s=5.0, state_timeout_s=0.3, targets_timeout_s=0.3))
    teleop = OmniCloneTeleop(OmniCloneTeleopConfig())
    features = {**hw_to_dataset_features(robot.action_features, "action"), **hw_to_dataset_features(robot.observation_features, "observation")}
    dataset = LeRobotDataset.create("test/unitree_fault", 50, features, root=tmp_path / "ds", robot_type=robot.name)
    processors = make_default_processors()
    events = {"exit_early": False, "stop_recording": False, "rerecord_episode": False}

    def episode(seconds):
        record_loop(robot=robot, events=events, fps=50, teleop_action_processor=processors[0], robot_action_processor=processors[1],
                    robot_observation_processor=processors[2], dataset=dataset, teleop=teleop, control_time_s=seconds, single_task="fault")

    teleop.connect()
    robot.connect()
    try:
        episode(1.0)
        dataset.save_episode()  # a good demonstration
        trigger = threading.Timer(0.5, (lambda: bridge.pause(1.0)) if fault == "frozen" else bridge.stop)
        trigger.start()
        with pytest.raises(BackendError, match=r"faulted and is damping \(stale state"):
            episode(4.0)
        trigger.join()
        assert robot.backend.phase == "damping"
        with pytest.raises(BackendError, match="faulted"):  # and it stays refused: no later episode records a damped robot
            robot.get_observation()
    finally:
        dataset.finalize()
        robot.disconnect()
        teleop.disconnect()
        bridge.stop()
    ds = LeRobotDataset("test/unitree_fault", root=tmp_path / "ds")
    assert ds.num_episodes == 1 and 40 <= ds.num_frames <= 51
