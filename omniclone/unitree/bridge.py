"""`SimBridge`: the simulated G1 behind the real robot's DDS interface (sim2sim over DDS).

`G1Sim` steps at physics rate (5 ms) in real time; every step applies the newest valid `LowCmd_`
from rt/lowcmd as the motors would — per joint tau = clip(kp (q - q_m) + kd (dq - dq_m) + tau_ff,
+-effort limit), through MuJoCo's position actuators with the command's gains — and publishes a
`LowState_` on rt/lowstate (joints, pelvis IMU, tick in ms of simulation time) with its CRC.

Motor modes of the bridge:
- `hold` until the first command: the start pose held with the embodiment's gains (a stand-in for the
  gantry a real robot hangs from before its controller starts);
- `command`: the newest command received, while it is younger than `command_timeout_s`;
- `damping`: commands stopped (controller killed or disconnected): kp = 0, kd = `damping_kd`;
  a new command takes over again.
With `gantry=True` a soft weld (a harness, solved implicitly by MuJoCo) holds the pelvis at its start
pose, like the elastic band of Unitree's MuJoCo simulator: for controllers that do not balance
(joint replay, start-up tests). Commands with a bad CRC, size or `mode_machine` are dropped and counted. `pause(seconds)` freezes
physics and publication (a stalled robot for fault tests).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.bodies import BODY_NAMES
from omniclone.embodiment.scene import SceneOptions, build_g1_spec
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT, JOINT_NAMES, KD, KP, NUM_JOINTS
from omniclone.motion.frame import ReferenceFrame
from omniclone.sim.g1sim import G1Sim, G1SimConfig
from omniclone.unitree.idl import TOPIC_LOWCMD, TOPIC_LOWSTATE, LowCmd_, LowState_
from omniclone.unitree.lowlevel import DAMPING_KD, LOWCMD, LOWSTATE, MODE_PR, MOTOR_ENABLED
from omniclone.unitree.transport import Participant

# A process running the bridge hands the GIL between its threads every 0.5 ms instead of Python's 5 ms,
# so a command arriving while the physics thread computes waits at most that long (`omniclone sim-bridge` sets it).
SWITCH_INTERVAL_S: float = 0.0005
START_POSES: tuple[str, ...] = ("default", "zero")
MODES: tuple[str, ...] = ("hold", "command", "damping")
G1_29DOF_MODE_MACHINE: int = 5  # what the bridge reports; a robot reports its own (5 or 6 for 29-DoF G1s)
ZERO_POSE_ROOT_HEIGHT: float = 0.793  # pelvis height with straight legs, feet on the floor
GANTRY_SOLREF: tuple[float, float] = (0.05, 1.0)  # soft weld: 50 ms time constant, critically damped


def gantry_model() -> mujoco.MjModel:
    """The G1 scene with a soft weld (equality "gantry") holding the pelvis to a world pose; see `anchor_gantry`."""
    spec = build_g1_spec(SceneOptions(with_head=True))
    weld = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name="gantry", name1=BODY_NAMES[0], objtype=mujoco.mjtObj.mjOBJ_BODY)
    weld.solref = GANTRY_SOLREF
    return spec.compile()


def anchor_gantry(sim: G1Sim) -> None:
    """Hold the pelvis where it is now (world point = pelvis origin, relative rotation = its inverse)."""
    m, d = sim.model, sim.data
    eq = m.equality("gantry").id
    body = m.body(BODY_NAMES[0]).id
    m.eq_data[eq, :3] = d.xpos[body]
    m.eq_data[eq, 3:6] = 0.0
    m.eq_data[eq, 6:10] = rot.quat_conj(d.xquat[body])
    m.eq_data[eq, 10] = 1.0  # torque scale


@dataclass
class BridgeConfig:
    interface: str = "lo"
    domain_id: int = 0
    start_pose: str = "default"  # "default" (knees bent) or "zero" (all joints 0, straight legs)
    command_timeout_s: float = 0.1  # no new LowCmd for this long: damping
    damping_kd: float = DAMPING_KD
    mode_machine: int = G1_29DOF_MODE_MACHINE
    realtime: bool = True  # physics paced to wall time (False: as fast as possible, for tests of the bridge itself)
    record: bool = False  # keep a per-step log (`SimBridge.log`)
    gantry: bool = False  # hold the pelvis at its start pose with a soft weld (a harness)

    def __post_init__(self) -> None:
        if self.start_pose not in START_POSES:
            raise ValueError(f"BridgeConfig.start_pose must be one of {START_POSES}, got {self.start_pose!r}")
        if not self.command_timeout_s > 0:
            raise ValueError(f"BridgeConfig.command_timeout_s must be positive, got {self.command_timeout_s}")


@dataclass
class BridgeLog:
    """One row per physics step (only with `record=True`)."""

    time: list[float] = field(default_factory=list)
    wall: list[float] = field(default_factory=list)  # perf_counter when that step's state was handed to DDS
    qpos: list[np.ndarray] = field(default_factory=list)
    qvel: list[np.ndarray] = field(default_factory=list)
    mode: list[str] = field(default_factory=list)
    command_seq: list[int] = field(default_factory=list)  # which received command was applied (0: none)
    kp: list[np.ndarray] = field(default_factory=list)
    q_target: list[np.ndarray] = field(default_factory=list)
    commands: list[tuple[float, int, np.ndarray]] = field(default_factory=list)  # (received, seq, record)


class SimBridge:
    """G1Sim publishing rt/lowstate and applying rt/lowcmd at physics rate (see the module docstring)."""

    def __init__(self, config: BridgeConfig = BridgeConfig()) -> None:
        self.config = config
        model = gantry_model() if config.gantry else None
        self.sim = G1Sim(G1SimConfig(decimation=1, with_body_states=False), model=model)
        m = self.sim.model
        self._act = np.array([m.actuator(n).id for n in JOINT_NAMES])
        self._dof = np.array([m.joint(n).dofadr[0] for n in JOINT_NAMES])
        self.reset()
        self._lock = threading.Lock()
        self._command: tuple[float, int, np.ndarray] | None = None  # (received, seq, record)
        self._stop = threading.Event()
        self._pause_until = 0.0
        self._thread: threading.Thread | None = None
        self.participant: Participant | None = None
        self.log = BridgeLog()
        self.mode = "hold"
        self.mode_changes: list[tuple[float, str]] = [(0.0, "hold")]
        self.steps = 0
        self.late_steps = 0
        self.pauses = 0
        self.commands_received = 0
        self.bad_crc = 0
        self.bad_size = 0
        self.wrong_mode_machine = 0
        self.started_wall: float | None = None

    # -- set-up ---------------------------------------------------------------------------------------

    def reset(self) -> None:
        if self.config.start_pose == "default":
            self.sim.reset()
            self._hold_q = DEFAULT_JOINT_POS.copy()
        else:
            q = np.zeros(NUM_JOINTS)
            z3 = np.zeros(3)
            self.sim.reset(ReferenceFrame(time=0.0, root_pos=np.array([0.0, 0.0, ZERO_POSE_ROOT_HEIGHT]), root_quat=np.array([1.0, 0, 0, 0]),
                                          joint_pos=q, joint_vel=q.copy(), root_lin_vel=z3, root_ang_vel=z3))
            self._hold_q = q
        if self.config.gantry:
            anchor_gantry(self.sim)
        self._template = LOWSTATE.new()
        self._template["version"] = (1, 0)
        self._template["mode_pr"] = MODE_PR
        self._template["mode_machine"] = self.config.mode_machine
        self._template["motor_state"]["mode"][:NUM_JOINTS] = MOTOR_ENABLED

    def start(self) -> "SimBridge":
        """Open DDS on the configured interface and start stepping (returns at once)."""
        self.participant = Participant(self.config.interface, self.config.domain_id)
        self._state_pub = self.participant.publisher(TOPIC_LOWSTATE, LowState_)
        self._cmd_sub = self.participant.subscriber(TOPIC_LOWCMD, LowCmd_, self._on_command)
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="omniclone-sim-bridge", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        if self.participant is not None:
            self.participant.close()
            self.participant = None

    def __enter__(self) -> "SimBridge":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def pause(self, seconds: float) -> None:
        """Freeze physics and stop publishing for `seconds` (commands keep arriving; the newest applies after)."""
        self._pause_until = time.perf_counter() + seconds
        self.pauses += 1

    # -- commands (DDS receive thread) ----------------------------------------------------------------

    def _on_command(self, data: bytes) -> None:
        now = time.perf_counter()
        cmd, fault = LOWCMD.verified(data)
        if fault is not None:
            setattr(self, fault, getattr(self, fault) + 1)  # bad_size or bad_crc
            return
        if int(cmd["mode_machine"]) != self.config.mode_machine:
            self.wrong_mode_machine += 1
            return
        with self._lock:
            self.commands_received += 1
            self._command = (now, self.commands_received, cmd)
            if self.config.record:
                self.log.commands.append(self._command)

    # -- physics thread -------------------------------------------------------------------------------

    def _motor_targets(self, now: float) -> tuple[str, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(mode, command seq, q, dq, kp, kd, tau) to apply at this step."""
        command = self._command
        zeros = np.zeros(NUM_JOINTS)
        if command is None:
            return "hold", 0, self._hold_q, zeros, KP, KD, zeros
        received, seq, cmd = command
        if now - received > self.config.command_timeout_s:
            return "damping", seq, zeros, zeros, zeros, np.full(NUM_JOINTS, self.config.damping_kd), zeros
        motors = cmd["motor_cmd"][:NUM_JOINTS]
        on = motors["mode"] == MOTOR_ENABLED
        f = lambda name: np.where(on, motors[name].astype(np.float64), 0.0)  # noqa: E731
        return "command", seq, f("q"), f("dq"), f("kp"), f("kd"), f("tau")

    def _step(self, q, dq, kp, kd, tau) -> None:
        """One physics step with the motors' PD law: position actuators re-parameterised with the command's gains."""
        m = self.sim.model
        a = self._act
        m.actuator_gainprm[a, 0] = kp
        m.actuator_biasprm[a, 0] = kd * dq + tau
        m.actuator_biasprm[a, 1] = -kp
        m.actuator_biasprm[a, 2] = -kd
        self.sim.step(q)

    def _publish(self) -> float:
        s = self.sim.state()
        d = self.sim.data
        rec = self._template.copy()
        rec["tick"] = int(round(s.time * 1000.0)) & 0xFFFFFFFF
        imu = rec["imu_state"]
        imu["quaternion"] = s.imu_quat
        imu["gyroscope"] = s.imu_gyro
        imu["accelerometer"] = s.imu_acc
        imu["rpy"] = rot.quat_to_euler_xyz(s.imu_quat)
        motors = rec["motor_state"][:NUM_JOINTS]
        motors["q"] = s.joint_pos
        motors["dq"] = s.joint_vel
        motors["ddq"] = d.qacc[self._dof]
        motors["tau_est"] = s.joint_torque
        data = LOWSTATE.encode(LOWSTATE.seal(rec))
        published = time.perf_counter()
        self._state_pub.write(data)
        return published

    def _set_mode(self, mode: str) -> None:
        if mode != self.mode:
            self.mode = mode
            self.mode_changes.append((self.sim.time, mode))

    def _run(self) -> None:
        dt = self.sim.physics_dt
        self.started_wall = due = time.perf_counter()
        self._publish()
        while not self._stop.is_set():
            now = time.perf_counter()
            if now < self._pause_until:
                time.sleep(min(self._pause_until - now, 0.01))
                due = time.perf_counter()
                continue
            mode, seq, q, dq, kp, kd, tau = self._motor_targets(now)
            self._set_mode(mode)
            self._step(q, dq, kp, kd, tau)
            wall = self._publish()
            self.steps += 1
            if self.config.record:
                log = self.log
                log.time.append(self.sim.time)
                log.wall.append(wall)
                log.qpos.append(self.sim.data.qpos.copy())
                log.qvel.append(self.sim.data.qvel.copy())
                log.mode.append(mode)
                log.command_seq.append(seq)
                log.kp.append(np.asarray(kp, dtype=np.float64).copy())
                log.q_target.append(np.asarray(q, dtype=np.float64).copy())
            due += dt
            if not self.config.realtime:
                continue
            delay = due - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            elif delay < -dt:
                self.late_steps += 1
                if delay < -10 * dt:
                    due = time.perf_counter()  # far behind (CPU starved): re-anchor rather than burst

    # -- reporting ------------------------------------------------------------------------------------

    @property
    def time(self) -> float:
        return self.sim.time

    def stats(self) -> dict:
        return {
            "sim_time_s": round(self.sim.time, 4),
            "steps": self.steps,
            "late_steps": self.late_steps,
            "mode": self.mode,
            "mode_changes": self.mode_changes,
            "commands_received": self.commands_received,
            "bad_crc": self.bad_crc,
            "bad_size": self.bad_size,
            "wrong_mode_machine": self.wrong_mode_machine,
            "states_published": self._state_pub.written if hasattr(self, "_state_pub") else 0,
            "pauses": self.pauses,
            "pelvis_height_m": round(float(self.sim.data.qpos[2]), 4),
        }


def fallen(bridge: SimBridge, min_height: float = 0.5 * DEFAULT_ROOT_HEIGHT) -> bool:
    """True when the simulated pelvis is below `min_height` (on the floor)."""
    return float(bridge.sim.data.qpos[2]) < min_height
