"""The Unitree humanoid (`unitree_hg`) low-level DDS messages: `LowCmd_` on rt/lowcmd, `LowState_` on rt/lowstate.

These IDL structs are the wire schema: type names, member names, types and order are those of
Unitree's SDK (`unitree_sdk2py.idl.unitree_hg.msg.dds_`), so a real G1 and the SDK match them.
Everything else about the messages (the numpy layout, CDR encoding, CRC) is derived from them in
`omniclone.unitree.wire`.
"""

# no `from __future__ import annotations`: cyclonedds reads these annotations as objects

from dataclasses import dataclass

import cyclonedds.idl as idl
import cyclonedds.idl.annotations as annotate
import cyclonedds.idl.types as types

TOPIC_LOWCMD: str = "rt/lowcmd"
TOPIC_LOWSTATE: str = "rt/lowstate"
NUM_MOTOR_SLOTS: int = 35  # the G1 29-DoF uses slots 0..28 in SDK joint order


@dataclass
@annotate.final
@annotate.autoid("sequential")
class MotorCmd_(idl.IdlStruct, typename="unitree_hg.msg.dds_.MotorCmd_"):
    mode: types.uint8  # 1 enable, 0 disable
    q: types.float32
    dq: types.float32
    tau: types.float32
    kp: types.float32
    kd: types.float32
    reserve: types.uint32


@dataclass
@annotate.final
@annotate.autoid("sequential")
class LowCmd_(idl.IdlStruct, typename="unitree_hg.msg.dds_.LowCmd_"):
    mode_pr: types.uint8  # 0: ankles and waist as pitch/roll joints (PR), 1: as motors A/B (AB)
    mode_machine: types.uint8  # must echo LowState_.mode_machine (the robot's model)
    motor_cmd: types.array[MotorCmd_, NUM_MOTOR_SLOTS]
    reserve: types.array[types.uint32, 4]
    crc: types.uint32


@dataclass
@annotate.final
@annotate.autoid("sequential")
class IMUState_(idl.IdlStruct, typename="unitree_hg.msg.dds_.IMUState_"):
    quaternion: types.array[types.float32, 4]  # w x y z
    gyroscope: types.array[types.float32, 3]  # rad/s, IMU frame
    accelerometer: types.array[types.float32, 3]  # m/s^2, IMU frame
    rpy: types.array[types.float32, 3]
    temperature: types.int16


@dataclass
@annotate.final
@annotate.autoid("sequential")
class MotorState_(idl.IdlStruct, typename="unitree_hg.msg.dds_.MotorState_"):
    mode: types.uint8
    q: types.float32
    dq: types.float32
    ddq: types.float32
    tau_est: types.float32
    temperature: types.array[types.int16, 2]
    vol: types.float32
    sensor: types.array[types.uint32, 2]
    motorstate: types.uint32
    reserve: types.array[types.uint32, 4]


@dataclass
@annotate.final
@annotate.autoid("sequential")
class LowState_(idl.IdlStruct, typename="unitree_hg.msg.dds_.LowState_"):
    version: types.array[types.uint32, 2]
    mode_pr: types.uint8
    mode_machine: types.uint8
    tick: types.uint32  # ms
    imu_state: IMUState_
    motor_state: types.array[MotorState_, NUM_MOTOR_SLOTS]
    wireless_remote: types.array[types.uint8, 40]
    reserve: types.array[types.uint32, 4]
    crc: types.uint32
