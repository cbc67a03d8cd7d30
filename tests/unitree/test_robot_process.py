"""The robot as its own process against the bridge: killed mid-run, Ctrl-C, and Unitree's SDK as the controller."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from omniclone.unitree.bridge import BridgeConfig, SimBridge
from omniclone.unitree.lowlevel import is_damping
from tests.helpers import interruptible
from tests.unitree.conftest import wait_until

pytestmark = [pytest.mark.slow, pytest.mark.realtime]

ROBOT = textwrap.dedent(
    """
    import sys, time
    from types import SimpleNamespace
    from omniclone.embodiment.g1 import DEFAULT_JOINT_POS
    from omniclone.runtime.unitree_backend import UnitreeBackend, UnitreeBackendConfig
    robot = UnitreeBackend(UnitreeBackendConfig(interface="lo", dds_domain_id=int(sys.argv[1]), startup_s=0.2))
    robot.connect()
    print("tracking", flush=True)
    try:
        while True:  # a 50 Hz loop holding the default pose, until killed or interrupted
            robot.read_state()
            robot.write_targets(SimpleNamespace(joints=DEFAULT_JOINT_POS, head=None, hands=None))
            time.sleep(0.02)
    except KeyboardInterrupt:
        print("interrupted", robot.phase, robot.damp_reason, flush=True)
        time.sleep(0.3)  # no disconnect: the back-end's own Ctrl-C handling must have damped
    """
)


def _start_robot(bridge: SimBridge) -> subprocess.Popen:
    """The robot process, tracking (the bridge applies its commands)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-c", ROBOT, str(bridge.config.domain_id)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env, preexec_fn=interruptible)
    assert proc.stdout.readline().strip() == "tracking"
    assert wait_until(lambda: bridge.mode == "command", 2.0)
    return proc


def test_robot_killed_mid_run_bridge_damps(domain_id):
    with SimBridge(BridgeConfig(domain_id=domain_id, gantry=True, record=True)) as bridge:
        proc = _start_robot(bridge)
        try:
            time.sleep(0.5)
            proc.kill()  # SIGKILL: no handler runs, no last command
            proc.wait(timeout=5)
            killed = time.perf_counter()
            last_command = bridge.log.commands[-1][0]
            assert wait_until(lambda: bridge.mode == "damping", 0.5)
            detected = time.perf_counter()
            assert not is_damping(bridge.log.commands[-1][2])  # the robot sent nothing but tracking commands
            time.sleep(0.2)
        finally:
            proc.kill()
    # Damping from the command timeout (0.1 s after the last command), then kp = 0 on every step.
    assert 0.1 <= detected - last_command < 0.15 and detected - killed < 0.15
    i = bridge.log.mode.index("damping")
    assert all(m == "damping" for m in bridge.log.mode[i:])
    assert all(np.all(kp == 0) for kp in bridge.log.kp[i:])
    assert bridge.stats()["mode"] == "damping"


def test_ctrl_c_sends_damping(domain_id):
    with SimBridge(BridgeConfig(domain_id=domain_id, gantry=True, record=True)) as bridge:
        proc = _start_robot(bridge)
        try:
            time.sleep(0.3)
            proc.send_signal(signal.SIGINT)
            out, _ = proc.communicate(timeout=10)
        finally:
            proc.kill()
    assert "interrupted damping Ctrl-C" in out
    commands = [rec for _, _, rec in bridge.log.commands]
    first = next(i for i, rec in enumerate(commands) if is_damping(rec))
    assert first > 10 and all(is_damping(rec) for rec in commands[first:])
    assert len(commands) - first >= 10  # the supervisor kept sending damping at 50 Hz until the process ended


SDK_CONTROLLER = textwrap.dedent(
    """
    import sys, time
    from unitree_sdk2py.core.channel import ChannelFactoryInitialize, ChannelPublisher, ChannelSubscriber
    from unitree_sdk2py.idl.default import unitree_hg_msg_dds__LowCmd_
    from unitree_sdk2py.idl.unitree_hg.msg.dds_ import LowCmd_, LowState_
    from unitree_sdk2py.utils.crc import CRC
    crc, states, bad = CRC(), [], [0]
    def on_state(msg):
        if crc.Crc(msg) == msg.crc: states.append(msg)
        else: bad[0] += 1
    ChannelFactoryInitialize(int(sys.argv[1]), "lo")
    sub = ChannelSubscriber("rt/lowstate", LowState_); sub.Init(on_state, 10)
    pub = ChannelPublisher("rt/lowcmd", LowCmd_); pub.Init()
    t0 = time.time()
    while not states and time.time() - t0 < 5: time.sleep(0.01)
    cmd = unitree_hg_msg_dds__LowCmd_()
    cmd.mode_machine = states[-1].mode_machine
    for k in range(50):
        for i in range(29):
            m = cmd.motor_cmd[i]; m.mode, m.q, m.kp, m.kd = 1, 0.0, 60.0, 2.0
        cmd.motor_cmd[15].q = -0.8  # left shoulder pitch forward
        cmd.crc = crc.Crc(cmd)
        pub.Write(cmd)
        time.sleep(0.02)
    print("sdk", len(states), bad[0], round(states[-1].motor_state[15].q, 3), flush=True)
    """
)


def test_unitree_sdk_drives_the_bridge(domain_id):
    # Unitree's own SDK (its IDL types, its CRC, its channels) as the controller: the bridge is wire-compatible.
    with SimBridge(BridgeConfig(domain_id=domain_id, gantry=True)) as bridge:
        out = subprocess.run([sys.executable, "-c", SDK_CONTROLLER, str(domain_id)], capture_output=True, text=True, timeout=60,
                             env={**os.environ, "OMP_NUM_THREADS": "1"})
        assert out.returncode == 0, out.stderr[-2000:]
        stats = bridge.stats()
    _, n_states, bad, shoulder = out.stdout.split()
    assert int(n_states) > 100 and int(bad) == 0  # the SDK accepts every state's CRC
    assert stats["commands_received"] >= 45 and stats["bad_crc"] == 0 and stats["wrong_mode_machine"] == 0
    assert float(shoulder) == pytest.approx(-0.8, abs=0.1)  # and the motors followed its commands
