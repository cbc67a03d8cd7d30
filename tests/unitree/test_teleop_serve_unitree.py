"""`omniclone teleop serve --robot unitree` against the DDS simulation bridge on `lo`: the teleop loop drives a
(simulated) G1 through Unitree's topics, and the robot damps when serving ends."""

import json
import socket
import threading
import time

import numpy as np
import pytest

from omniclone.cli import main
from omniclone.embodiment import DEFAULT_JOINT_POS
from omniclone.teleop.sender import Sender, stream
from omniclone.teleop.sources import MotionSource
from omniclone.unitree.bridge import BridgeConfig, SimBridge
from tests.helpers import swaying_clip

pytestmark = pytest.mark.realtime  # wall-clock timing of a loop: runs alone, after the parallel part

ELBOWS = (18, 25)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_teleop_serve_drives_the_g1_over_dds_and_damps_at_the_end(domain_id, capsys, tmp_path):
    clip = swaying_clip(seconds=2.0)
    clip.joint_pos[:] = DEFAULT_JOINT_POS
    clip.joint_pos[:, list(ELBOWS)] += 0.4  # both elbows bent, held
    port = _free_port()
    bridge = SimBridge(BridgeConfig(domain_id=domain_id, gantry=True, record=True)).start()
    stop = threading.Event()
    sender = threading.Thread(target=lambda: stream(MotionSource(clip, 50.0, loop=True), Sender(("127.0.0.1", port)), rate_hz=50.0, stop=stop), daemon=True)
    sender.start()  # packets before the server binds (during the robot's 3 s start-up) are simply lost
    try:
        code = main(["teleop", "serve", "--robot", "unitree", "--interface", "lo", "--dds-domain", str(domain_id), "--controller", "replay",
                     "--listen", f"127.0.0.1:{port}", "--duration", "3", "--log", str(tmp_path / "serve.jsonl"), "--quiet", "--ramp", "0.5"])
    finally:
        stop.set()
        sender.join(timeout=5)
        time.sleep(0.25)  # the bridge's command timeout: no command since the back-end's disconnect
        bridge.stop()
    out = capsys.readouterr().out
    assert code == 0 and "robot unitree" in out and "final mode tracking" in out
    robot = json.loads((tmp_path / "serve.summary.json").read_text())["robot"]
    assert robot["unitree_damp_reason"] is None, f"the back-end damped while serving: {robot}"  # e.g. the loop starved of the GIL past 0.1 s
    assert robot["unitree_phase"] == "track" and robot["unitree_targets_sent"] >= 140
    commanded = [q for q, mode, kp in zip(bridge.log.q_target, bridge.log.mode, bridge.log.kp) if mode == "command" and np.all(kp > 0)]  # not the damping
    assert bridge.commands_received > 150 + 100  # the back-end's 3 s start-up, then the teleop loop's ticks
    np.testing.assert_allclose(commanded[-1][list(ELBOWS)], DEFAULT_JOINT_POS[list(ELBOWS)] + 0.4, atol=0.02)  # the operator's pose
    assert bridge.mode == "damping" and np.all(bridge.log.kp[-1] == 0)
