"""The G1's low-level interface over DDS: build `LowCmd_` records, read `LowState_` records, and a client.

Slots 0..28 of the 35 motor slots are the G1's joints in SDK order (`embodiment.JOINT_NAMES`); the
rest are disabled. A motor in mode 1 runs tau = kp (q - q_m) + kd (dq - dq_m) + tau_ff at its
driver's rate, clipped to its effort limit. Damping mode is kp = 0, kd = `DAMPING_KD`: the robot
goes limp but slowly (what Unitree's deploy examples send on a fault).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.g1 import DEFAULT_ROOT_HEIGHT, NUM_JOINTS
from omniclone.embodiment.state import RobotState
from omniclone.unitree.config import DAMPING_KD
from omniclone.unitree.idl import TOPIC_LOWCMD, TOPIC_LOWSTATE, LowCmd_, LowState_
from omniclone.unitree.transport import Participant
from omniclone.unitree.wire import Layout

LOWCMD = Layout(LowCmd_)
LOWSTATE = Layout(LowState_)
MOTOR_ENABLED: int = 1
MODE_PR: int = 0  # ankles and waist commanded as pitch/roll joints, as the MJCF models them


def joint_command(
    q: np.ndarray, kp: np.ndarray, kd: np.ndarray, *, mode_machine: int,
    dq: np.ndarray | float = 0.0, tau: np.ndarray | float = 0.0,
) -> np.ndarray:
    """A sealed `LowCmd_` record driving the 29 joints to q with gains kp, kd (feed-forward dq, tau)."""
    cmd = LOWCMD.new()
    cmd["mode_pr"] = MODE_PR
    cmd["mode_machine"] = mode_machine
    motors = cmd["motor_cmd"][:NUM_JOINTS]
    motors["mode"] = MOTOR_ENABLED
    motors["q"] = q
    motors["dq"] = dq
    motors["tau"] = tau
    motors["kp"] = kp
    motors["kd"] = kd
    return LOWCMD.seal(cmd)


def damping_command(mode_machine: int, kd: float = DAMPING_KD) -> np.ndarray:
    """A sealed `LowCmd_` record putting every joint in damping mode (kp = 0)."""
    zeros = np.zeros(NUM_JOINTS)
    return joint_command(zeros, zeros, np.full(NUM_JOINTS, kd), mode_machine=mode_machine)


def is_damping(cmd: np.ndarray) -> bool:
    """True when a `LowCmd_` record commands no stiffness on any joint (damping or disabled)."""
    motors = cmd["motor_cmd"][:NUM_JOINTS]
    return bool(np.all((motors["kp"] == 0) | (motors["mode"] != MOTOR_ENABLED)))


def tilt_of(quat_wxyz: np.ndarray) -> float:
    """Angle (rad) between the body's z axis and the world's vertical."""
    w, x, y, z = np.asarray(quat_wxyz, dtype=np.float64) / max(np.linalg.norm(quat_wxyz), 1e-12)
    return float(np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0)))


def robot_state(state: np.ndarray, time_s: float) -> RobotState:
    """`RobotState` from a `LowState_` record, as the hardware measures it.

    The pelvis IMU frame is the pelvis frame (the MJCF's imu_in_pelvis site is unrotated), so
    root_quat = imu_quat and root_ang_vel is the gyro rotated to the world. The robot does not measure
    its global position or linear velocity: root_pos is the origin at the nominal standing height and
    root_lin_vel zero, by convention.
    """
    motors = state["motor_state"][:NUM_JOINTS]
    imu = state["imu_state"]
    quat = rot.quat_normalize(imu["quaternion"].astype(np.float64))
    gyro = imu["gyroscope"].astype(np.float64)
    return RobotState(
        time=time_s,
        joint_pos=motors["q"].astype(np.float64),
        joint_vel=motors["dq"].astype(np.float64),
        root_pos=np.array([0.0, 0.0, DEFAULT_ROOT_HEIGHT]),
        root_quat=quat,
        root_lin_vel=np.zeros(3),
        root_ang_vel=rot.quat_apply(quat, gyro),
        imu_quat=quat.copy(),
        imu_gyro=gyro,
        imu_acc=imu["accelerometer"].astype(np.float64),
        joint_torque=motors["tau_est"].astype(np.float64),
    )


@dataclass
class ReceivedState:
    record: np.ndarray  # LowState_ record
    received: float  # time.perf_counter() at reception
    seq: int  # count of valid states received so far, this one included


class LowLevelClient:
    """Robot side of the low-level interface: subscribes rt/lowstate (CRC-checked), publishes rt/lowcmd.

    States with a bad CRC or size are dropped and counted; `latest()` is the newest good one.
    """

    def __init__(self, interface: str = "lo", domain_id: int = 0) -> None:
        self.participant = Participant(interface, domain_id)
        self._cond = threading.Condition()
        self._latest: ReceivedState | None = None
        self.states = 0
        self.bad_crc = 0
        self.bad_size = 0
        self.commands = 0
        self._cmd_pub = self.participant.publisher(TOPIC_LOWCMD, LowCmd_)
        self._state_sub = self.participant.subscriber(TOPIC_LOWSTATE, LowState_, self._on_state)
        self._cmd_probe = self.participant.reader(TOPIC_LOWCMD, LowCmd_)  # sees who else commands

    def _on_state(self, data: bytes) -> None:
        now = time.perf_counter()
        record, fault = LOWSTATE.verified(data)
        if fault is not None:
            setattr(self, fault, getattr(self, fault) + 1)  # bad_size or bad_crc
            return
        with self._cond:
            self.states += 1
            self._latest = ReceivedState(record, now, self.states)
            self._cond.notify_all()

    def latest(self) -> ReceivedState | None:
        return self._latest

    def wait_state(self, timeout: float, after_seq: int = 0) -> ReceivedState | None:
        """The newest good state once one newer than `after_seq` arrived; None on timeout."""
        with self._cond:
            self._cond.wait_for(lambda: self._latest is not None and self._latest.seq > after_seq, timeout)
            latest = self._latest
        return latest if latest is not None and latest.seq > after_seq else None

    def send(self, cmd: np.ndarray) -> None:
        """Publish a sealed `LowCmd_` record."""
        self._cmd_pub.write(LOWCMD.encode(cmd))
        self.commands += 1

    def other_lowcmd_publishers(self) -> int:
        """How many writers besides this client are matched on rt/lowcmd (the robot's own controllers)."""
        return max(0, len(self._cmd_probe.get_matched_publications()) - 1)

    def stats(self) -> dict[str, int]:
        return {"states": self.states, "bad_crc": self.bad_crc, "bad_size": self.bad_size, "commands": self.commands,
                "receive_errors": self._state_sub.errors}

    def close(self) -> None:
        self.participant.close()
