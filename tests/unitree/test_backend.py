"""Back-end `unitree` against the DDS simulation bridge on loopback: start-up, tracking, stop, and the faults.

The bridge runs G1Sim at physics rate in real time; the back-end talks to it through rt/lowcmd and
rt/lowstate on `lo` exactly as it would to a G1 (each test in its own DDS domain).
"""

import threading
import time

import mujoco
from cyclonedds.core import DDSException
import numpy as np
import pytest

from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, JOINT_NAMES, KD, KP
from omniclone.sim.g1sim import G1Sim, G1SimConfig
from omniclone.runtime.backend import BackendError
from omniclone.runtime.unitree_backend import UnitreeBackend, UnitreeBackendConfig, minimum_jerk
from omniclone.unitree.bridge import BridgeConfig, SimBridge, gantry_model
from omniclone.unitree.idl import TOPIC_LOWCMD, TOPIC_LOWSTATE, LowCmd_, LowState_
from omniclone.unitree.lowlevel import LOWCMD, LOWSTATE, is_damping, joint_command
from omniclone.unitree.transport import Participant
from tests.helpers import swaying_clip
from tests.unitree.conftest import run_50hz, targets, wait_until

pytestmark = [pytest.mark.slow, pytest.mark.realtime]


def _robot(domain_id: int, **kw) -> UnitreeBackend:
    # Looser watchdogs than the robot's defaults (0.1 s) where a test does not exercise them: a shared 2-core CI
    # machine can stall a Python thread for 100 ms.
    kw = {"targets_timeout_s": 0.3, "state_timeout_s": 0.3, **kw}
    return UnitreeBackend(UnitreeBackendConfig(interface="lo", dds_domain_id=domain_id, **kw))


def _direct_run(bridge: SimBridge, start_step: int, steps: int) -> np.ndarray:
    """The `sim` back-end's physics (G1Sim, same harness) fed, physics step by physics step, exactly the motor
    targets and gains the bridge applied (its log): the joints after each step. No clock is involved, so the
    comparison is deterministic; how long each 20 ms target lasted over DDS is a separate, reported fact."""
    sim = G1Sim(G1SimConfig(decimation=1, with_body_states=False), model=gantry_model())
    sim.model.eq_data[:] = bridge.sim.model.eq_data  # the same harness anchor
    sim.data.qpos[:] = bridge.log.qpos[start_step - 1]
    sim.data.qvel[:] = bridge.log.qvel[start_step - 1]
    mujoco.mj_forward(sim.model, sim.data)
    act = np.array([sim.model.actuator(n).id for n in JOINT_NAMES])
    joints = []
    for i in range(start_step, start_step + steps):
        kp = bridge.log.kp[i]
        sim.model.actuator_gainprm[act, 0] = kp  # the motors' PD law, as the bridge parameterises it
        sim.model.actuator_biasprm[act, 0] = 0.0
        sim.model.actuator_biasprm[act, 1] = -kp
        sim.model.actuator_biasprm[act, 2] = -KD.astype(np.float32)  # the gains travel as float32
        sim.step(bridge.log.q_target[i])
        joints.append(sim.data.qpos[7:36].copy())
    return np.array(joints)


def test_stand_up_track_and_stop_match_the_sim_backend(domain_id):
    bridge = SimBridge(BridgeConfig(domain_id=domain_id, start_pose="zero", gantry=True, record=True)).start()
    robot = _robot(domain_id, startup_s=1.5)
    try:
        robot.connect()
        assert robot.phase == "hold" and robot.startup_ticks == 75
        # Stand up smoothly: the start-up commands follow the minimum-jerk path from the pose the robot
        # reported (straight legs, ~0) to the default pose.
        startup = np.array([rec["motor_cmd"]["q"][:29] for _, _, rec in bridge.log.commands[:75]]).astype(np.float64)
        s = np.array([minimum_jerk((k + 1) / 75) for k in range(75)])
        q0 = (startup[0] - s[0] * DEFAULT_JOINT_POS) / (1 - s[0])
        assert np.abs(q0).max() < 0.05
        np.testing.assert_allclose(startup, q0 + s[:, None] * (DEFAULT_JOINT_POS - q0), atol=1e-5)
        assert np.abs(np.diff(startup, axis=0)).max() < 1.9 * np.abs(DEFAULT_JOINT_POS).max() / 75  # peak speed 1.875x mean
        at_default = robot.read_state().joint_pos
        # At the default pose: legs within 0.1 rad; waist pitch and arms sag under gravity with mjlab's soft gains
        # (a tracker compensates; the fixed PD targets of a start-up cannot).
        assert np.abs(at_default - DEFAULT_JOINT_POS)[:12].max() < 0.1

        clip = swaying_clip(seconds=5.0, fps=50.0)
        states = run_50hz(robot, lambda k: clip.joint_pos[k], 250)
        assert robot.phase == "track" and robot.targets_sent == 250
        assert robot.stats()["unitree_bad_crc"] == 0
        robot.disconnect()
        assert robot.damp_reason == "stop"
        time.sleep(0.2)
    finally:
        robot.disconnect()
        bridge.stop()

    # Stop into damping: after the last tracking command the bridge applied only damping (kp = 0), then timed out into it.
    log = bridge.log
    seq_of = {seq: rec for _, seq, rec in log.commands}
    # (the clip starts at the default pose, like the hold commands before it: find it by its second frame)
    second = [seq for _, seq, rec in log.commands if np.array_equal(rec["motor_cmd"]["q"][:29], clip.joint_pos[1].astype(np.float32))]
    first_track = second[0] - 1
    last_track = first_track + 249
    for j in range(250):  # every tracking command arrived, in order, intact
        assert np.array_equal(seq_of[first_track + j]["motor_cmd"]["q"][:29], clip.joint_pos[j].astype(np.float32))
    assert all(is_damping(seq_of[s]) for s in seq_of if s > last_track)
    assert bridge.mode == "damping"
    steps_after = [i for i, s in enumerate(log.command_seq) if s > last_track]
    assert steps_after and all(np.all(log.kp[i] == 0) for i in steps_after)

    # The same targets on the sim back-end's physics, step for step as the bridge applied them: identical motion.
    start = log.command_seq.index(first_track)
    end = 1 + max(i for i, s in enumerate(log.command_seq) if s <= last_track)  # past the last step on a tracking command
    # The embodiment's gains throughout, except where the robot's loop stalled past the bridge's command timeout
    # (0.1 s; a loaded machine): then the bridge damps on its own (kp = 0) until the next command, as a real G1 does.
    ours = [np.array_equal(log.kp[i], KP.astype(np.float32)) for i in range(start, end)]
    damped = [not np.any(log.kp[i]) for i in range(start, end)]
    assert all(a or b for a, b in zip(ours, damped)) and sum(damped) <= 0.05 * len(ours)
    direct_joints = _direct_run(bridge, start, end - start)
    bridge_joints = np.array([q[7:36] for q in log.qpos[start:end]])
    err = np.abs(bridge_joints - direct_joints)
    held = np.bincount(np.array(log.command_seq[start:end]) - first_track)
    print(f"bridge vs direct G1Sim: max {err.max():.2e} rad; physics steps per 20 ms target over DDS: "
          f"{held.min()} to {held.max()} (mean {held.mean():.2f})")
    assert err.max() < 1e-6
    # It tracks (PD lag only): at the bridge step each target arrived, the joints are near the reference.
    # (a target that a late physics step of the bridge never applied, superseded by the next one, is left out)
    applied = [j for j in range(50, 250) if first_track + j in log.command_seq]
    assert len(applied) >= 190
    arrived = np.array([log.command_seq.index(first_track + j) for j in applied])
    assert np.abs(np.array([q[7:36] for q in np.array(log.qpos)[arrived]]) - clip.joint_pos[applied]).mean() < 0.1
    # And the robot saw the bridge's states: each state it read is one the bridge published (float32 on the wire).
    published = np.array([q[7:36] for q in log.qpos]).astype(np.float32)
    for state in states[::25]:
        assert np.abs(published - state.joint_pos.astype(np.float32)).max(axis=1).min() < 1e-6


def test_bridge_pause_makes_the_robot_damp(domain_id):
    bridge = SimBridge(BridgeConfig(domain_id=domain_id, gantry=True, record=True)).start()
    robot = _robot(domain_id, startup_s=0.2, state_timeout_s=0.1)
    stop = threading.Event()
    loop = threading.Thread(target=lambda: [run_50hz(robot, lambda k: DEFAULT_JOINT_POS, 1) for _ in iter(stop.is_set, True)])
    try:
        robot.connect()
        loop.start()  # the control loop keeps running throughout
        assert wait_until(lambda: robot.targets_sent >= 25, 2.0)
        assert robot.phase == "track"
        paused_at = bridge.steps
        t_pause = time.perf_counter()
        bridge.pause(0.2)
        assert wait_until(lambda: robot.phase == "damping", 0.3)
        detected_after = time.perf_counter() - t_pause
        assert robot.damp_reason.startswith("stale state")
        assert 0.09 <= detected_after < 0.15  # state_timeout_s = 0.1 after the last state (<= 5 ms before the pause); 100 Hz checks
        assert wait_until(lambda: robot.targets_ignored >= 10, 1.0)  # the back-end ignores the loop from now on
        assert robot.phase == "damping"
    finally:
        stop.set()
        if loop.is_alive():
            loop.join()
        robot.disconnect()
        bridge.stop()
    # After the pause the bridge applied the robot's damping commands at once.
    resumed = bridge.log.command_seq[paused_at + 1 :]
    cmds = {seq: rec for _, seq, rec in bridge.log.commands}
    assert resumed and all(is_damping(cmds[s]) for s in resumed[1:])


def test_bad_crc_messages_are_rejected_and_counted(domain_id):
    bridge = SimBridge(BridgeConfig(domain_id=domain_id, gantry=True, record=True)).start()
    robot = _robot(domain_id, startup_s=0.2)
    try:
        robot.connect()
        rogue = Participant("lo", domain_id)
        cmd_pub = rogue.publisher(TOPIC_LOWCMD, LowCmd_)
        state_pub = rogue.publisher(TOPIC_LOWSTATE, LowState_)
        wild = joint_command(np.full(29, 1.5), KP, KD, mode_machine=5)
        wild["crc"] ^= 0xDEAD
        fake_state = LOWSTATE.seal(LOWSTATE.new())
        fake_state["motor_state"]["q"][:29] = 2.0  # changed after sealing: bad CRC
        assert wait_until(lambda: cmd_pub.matched_subscribers() >= 2 and state_pub.matched_subscribers() >= 1, 2.0)
        for _ in range(10):
            cmd_pub.write(LOWCMD.encode(wild))
            state_pub.write(LOWSTATE.encode(fake_state))
            robot.write_targets(targets(DEFAULT_JOINT_POS))
            time.sleep(0.02)
        assert robot.phase == "track"  # forged states do not disturb the robot
        with pytest.raises(DDSException):  # a truncated sample does not even leave: cyclonedds checks it against the type
            cmd_pub.write(LOWCMD.encode(wild)[:-8])
        assert wait_until(lambda: bridge.bad_crc == 10, 1.0)
        assert wait_until(lambda: robot.stats()["unitree_bad_crc"] == 10, 1.0), robot.stats()
        assert np.abs(robot.read_state().joint_pos - 2.0).min() > 0.3  # the forged state never reached the robot
        rogue.close()
    finally:
        robot.disconnect()
        bridge.stop()
    assert not any(np.allclose(q, 1.5) for q in bridge.log.q_target)  # the forged command never reached the motors


def test_fall_detected_from_imu_tilt(domain_id):
    # No harness and a controller that does not balance: the robot falls within ~2 s of holding its pose.
    bridge = SimBridge(BridgeConfig(domain_id=domain_id)).start()
    robot = _robot(domain_id, startup_s=0.0, max_tilt_rad=0.6)
    try:
        robot.connect()
        assert wait_until(lambda: robot.phase == "damping", 6.0, poll=0.02)
        assert robot.damp_reason.startswith("fall: pelvis tilt")
        assert wait_until(lambda: bridge.commands_received > 0 and bridge.mode == "command", 1.0)
    finally:
        robot.disconnect()
        bridge.stop()


def test_silent_control_loop_makes_the_robot_damp(domain_id):
    bridge = SimBridge(BridgeConfig(domain_id=domain_id, gantry=True)).start()
    robot = _robot(domain_id, startup_s=0.2, targets_timeout_s=0.1)
    try:
        robot.connect()
        time.sleep(0.3)
        assert robot.phase == "hold"  # before the first targets the back-end holds the default pose itself
        run_50hz(robot, lambda k: DEFAULT_JOINT_POS, 10)
        t_last = time.perf_counter()
        assert wait_until(lambda: robot.phase == "damping", 0.3)
        assert 0.08 <= time.perf_counter() - t_last < 0.15  # 0.1 s after the last targets (sent <= 20 ms before t_last)
        assert robot.damp_reason.startswith("control loop silent")
        assert wait_until(lambda: is_damping(bridge._command[2]), 0.2)
    finally:
        robot.disconnect()
        bridge.stop()


def test_connect_fails_clearly_without_a_robot(domain_id):
    robot = _robot(domain_id, connect_timeout_s=0.5)
    with pytest.raises(BackendError, match="no valid rt/lowstate on interface 'lo'.*sim-bridge"):
        robot.connect()


def test_second_controller_is_refused(domain_id):
    bridge = SimBridge(BridgeConfig(domain_id=domain_id, gantry=True)).start()
    first, second = _robot(domain_id, startup_s=0.2), _robot(domain_id)
    try:
        first.connect()
        with pytest.raises(BackendError, match="other publisher"):
            second.connect()
    finally:
        first.disconnect()
        bridge.stop()
