"""`omniclone_g1` with `--robot.backend=unitree` against the DDS simulation bridge on `lo`: the LeRobot robot
drives a (simulated) G1 through Unitree's topics exactly as it drives the embedded `sim` back-end."""

import time

import numpy as np
import pytest

from omniclone.collect import OmniCloneG1, OmniCloneG1Config
from omniclone.collect.backend import BackendError
from omniclone.collect.layout import default_command
from omniclone.embodiment import DEFAULT_JOINT_POS
from omniclone.unitree.bridge import BridgeConfig, SimBridge
from omniclone.unitree.config import UnitreeBackendConfig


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
