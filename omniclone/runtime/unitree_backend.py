"""Back-end `unitree`: the real G1 (or `omniclone sim-bridge`) over DDS, for every loop of `runtime.loop`.

It implements `RobotBackend` (`omniclone.runtime.backend`) and raises its `BackendError`:
`connect`, `disconnect`, `read_state`, `read_hands`, `write_targets(targets)` (anything with `.joints`
(29,), `.head` (2,), `.hands` (12,)), `camera`, `camera_shape`, `stats`, `max_clock_slew`.

Phases: `startup` (inside `connect`: the joints move from the pose the robot reports to the default
pose along a minimum-jerk path, `startup_s` long) -> `hold` (the default pose, until the control loop's
first targets) -> `track` (every `write_targets` is sent at once as one `LowCmd_` with the
the controller's actuation model: its gains and default pose) -> `damping` (latched until `disconnect`). A supervisor thread checks at
100 Hz and damps on: stale state (no valid rt/lowstate for `state_timeout_s`), a silent control loop
(no targets for `targets_timeout_s` while tracking), a fall (pelvis IMU tilt beyond `max_tilt_rad`);
Ctrl-C, process exit and `disconnect` damp too. In damping it keeps sending the damping command at
50 Hz, and `write_targets` is ignored (counted).

What the low-level interface does not carry: the head (G1-Comp) and the hands have their own
drivers, and the D455 its own stream; `read_hands()` and `state.head_pos` echo the latest commanded
values (stats say so), and `camera` is None.
"""

from __future__ import annotations

import atexit
import logging
import signal
import threading
import time
from typing import Any

import numpy as np

from omniclone.embodiment import head as H
from omniclone.embodiment.actuation import MJLAB_ACTUATION, ActuationModel
from omniclone.embodiment.g1 import NUM_JOINTS
from omniclone.embodiment.state import RobotState
from omniclone.embodiment.timing import POLICY_DT
from omniclone.runtime.backend import BackendError
from omniclone.unitree.config import UnitreeBackendConfig
from omniclone.unitree.lowlevel import LowLevelClient, damping_command, joint_command, robot_state, tilt_of

logger = logging.getLogger(__name__)

PHASES: tuple[str, ...] = ("disconnected", "startup", "hold", "track", "damping")
NUM_HAND_JOINTS: int = 12
SUPERVISOR_HZ: float = 100.0


def minimum_jerk(s: float) -> float:
    """0 -> 1 with zero velocity and acceleration at both ends."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


class UnitreeBackend:
    """The G1 over Unitree's low-level DDS interface (see the module docstring)."""

    camera = None
    camera_shape: tuple[int, int, int] = (H.HEAD_CAMERA_HEIGHT, H.HEAD_CAMERA_WIDTH, 3)
    max_clock_slew = 0.01

    def __init__(self, config: UnitreeBackendConfig = UnitreeBackendConfig(), actuation: ActuationModel = MJLAB_ACTUATION) -> None:
        self.config = config
        self.actuation = actuation  # the gains sent with every joint command, and the pose the robot stands up to
        self.client: LowLevelClient | None = None
        self.phase = "disconnected"
        self.damp_reason: str | None = None
        self.damp_time: float | None = None  # robot clock
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._supervisor: threading.Thread | None = None
        self._t0 = 0.0
        self._mode_machine = 0
        self._last_targets = 0.0
        self._head = H.HEAD_DEFAULT.copy()
        self._hands = np.zeros(NUM_HAND_JOINTS)
        self._previous_sigint = None
        self.targets_sent = 0
        self.targets_ignored = 0
        self.max_state_age_ms = 0.0
        self.max_tilt = 0.0
        self.startup_ticks = 0

    # -- lifecycle ------------------------------------------------------------------------------------

    def connect(self) -> None:
        try:
            self._connect()
        except BackendError as exc:
            raise BackendError(f"unitree back-end on {self.config.interface!r}: {exc}") from exc

    def _connect(self) -> None:
        cfg = self.config
        self.client = LowLevelClient(cfg.interface, cfg.dds_domain_id)
        first = self.client.wait_state(cfg.connect_timeout_s)
        if first is None:
            self.client.close()
            self.client = None
            raise BackendError(
                f"unitree: no valid rt/lowstate on interface {cfg.interface!r} (DDS domain {cfg.dds_domain_id}) within "
                f"{cfg.connect_timeout_s} s; is the robot on (or `omniclone sim-bridge --interface {cfg.interface}` running)?"
            )
        self._t0 = time.perf_counter()
        self._mode_machine = int(first.record["mode_machine"])
        others = self.client.other_lowcmd_publishers() if cfg.require_exclusive else 0
        if others:
            self.client.close()
            self.client = None
            raise BackendError(
                f"unitree: {others} other publisher(s) on rt/lowcmd (the robot's own controller?); put the G1 in debug "
                "mode (damping, then L2+R2 on the remote) before connecting"
            )
        self._install_stop_hooks()
        self.phase = "startup"
        self._stop.clear()
        self._supervisor = threading.Thread(target=self._supervise, name="omniclone-unitree-supervisor", daemon=True)
        self._supervisor.start()
        self._startup()
        logger.info("unitree: connected on %s, at the default pose after %.1f s", cfg.interface, self.config.startup_s)

    def _startup(self) -> None:
        start = self.client.latest()
        q0 = robot_state(start.record, 0.0).joint_pos
        ticks = max(1, int(round(self.config.startup_s / POLICY_DT)))
        due = time.perf_counter()
        for k in range(1, ticks + 1):
            with self._lock:
                if self.phase != "startup":
                    break
                q = q0 + minimum_jerk(k / ticks) * (self.actuation.default_joint_pos - q0)
                self.client.send(joint_command(q, self.actuation.kp, self.actuation.kd, mode_machine=self._mode_machine))
                self.startup_ticks += 1
            due += POLICY_DT
            time.sleep(max(0.0, due - time.perf_counter()))
        with self._lock:
            if self.phase != "startup":
                raise BackendError(f"unitree: start-up aborted, the robot is in damping ({self.damp_reason})")
            self.phase = "hold"

    def disconnect(self) -> None:
        if self.client is None:
            return
        self.damp("stop")
        for _ in range(5):  # the last commands the motors see are damping, whatever else was in flight
            time.sleep(POLICY_DT)
            with self._lock:
                self.client.send(damping_command(self._mode_machine, self.config.damping_kd))
        self._stop.set()
        if self._supervisor is not None:
            self._supervisor.join(timeout=2.0)
            self._supervisor = None
        self._remove_stop_hooks()
        self.client.close()
        self.client = None
        self.phase = "disconnected"

    # -- faults ---------------------------------------------------------------------------------------

    @property
    def fault(self) -> str | None:
        """Why the robot went into damping, unless it was asked to stop (None while it runs normally)."""
        return self.damp_reason if self.phase == "damping" and self.damp_reason != "stop" else None

    def damp(self, reason: str) -> None:
        """Switch every motor to damping now and stay there until `disconnect` (idempotent)."""
        with self._lock:
            if self.phase in ("damping", "disconnected") or self.client is None:
                return
            self.phase = "damping"
            self.damp_reason = reason
            self.damp_time = time.perf_counter() - self._t0
            self.client.send(damping_command(self._mode_machine, self.config.damping_kd))
        if reason != "stop":
            logger.warning("unitree: damping mode (%s)", reason)

    def _supervise(self) -> None:
        cfg = self.config
        period = 1.0 / SUPERVISOR_HZ
        send_every = max(1, int(round(POLICY_DT / period)))
        k = 0
        while not self._stop.wait(period):
            k += 1
            now = time.perf_counter()
            latest = self.client.latest()
            age = now - latest.received
            with self._lock:
                phase = self.phase
                if phase in ("startup", "hold", "track"):
                    self.max_state_age_ms = max(self.max_state_age_ms, 1e3 * age)
                    tilt = tilt_of(latest.record["imu_state"]["quaternion"])
                    self.max_tilt = max(self.max_tilt, tilt)
                    if age > cfg.state_timeout_s:
                        self.damp(f"stale state: no valid rt/lowstate for {1e3 * age:.0f} ms")
                    elif tilt > cfg.max_tilt_rad:
                        self.damp(f"fall: pelvis tilt {tilt:.2f} rad > {cfg.max_tilt_rad:.2f}")
                    elif phase == "track" and now - self._last_targets > cfg.targets_timeout_s:
                        self.damp(f"control loop silent for {1e3 * (now - self._last_targets):.0f} ms")
                if k % send_every:
                    continue
                if self.phase == "hold":
                    self.client.send(joint_command(self.actuation.default_joint_pos, self.actuation.kp, self.actuation.kd, mode_machine=self._mode_machine))
                elif self.phase == "damping":
                    self.client.send(damping_command(self._mode_machine, cfg.damping_kd))

    def _install_stop_hooks(self) -> None:
        atexit.register(self._at_exit)
        if self.config.damp_on_sigint and threading.current_thread() is threading.main_thread():
            self._previous_sigint = signal.getsignal(signal.SIGINT)
            signal.signal(signal.SIGINT, self._on_sigint)

    def _remove_stop_hooks(self) -> None:
        atexit.unregister(self._at_exit)
        if self._previous_sigint is not None:
            signal.signal(signal.SIGINT, self._previous_sigint)
            self._previous_sigint = None

    def _on_sigint(self, signum, frame) -> None:
        self.damp("Ctrl-C")
        previous = self._previous_sigint
        if callable(previous):
            previous(signum, frame)
        elif previous != signal.SIG_IGN:
            raise KeyboardInterrupt

    def _at_exit(self) -> None:
        self.damp("process exit")
        if self.client is not None:
            for _ in range(3):
                self.client.send(damping_command(self._mode_machine, self.config.damping_kd))
                time.sleep(POLICY_DT)

    # -- the control loop's calls ---------------------------------------------------------------------

    def read_state(self) -> RobotState:
        """The newest valid state; `time` is its reception time on the robot clock (s since connect)."""
        latest = self.client.latest()
        state = robot_state(latest.record, latest.received - self._t0)
        state.head_pos = self._head.copy()
        return state

    def read_hands(self) -> np.ndarray:
        return self._hands.copy()

    def write_targets(self, targets: Any) -> None:
        """Send PD targets (`targets.joints`, 29) now with the embodiment's gains, unless in damping."""
        joints = np.asarray(targets.joints, dtype=np.float64)
        if joints.shape != (NUM_JOINTS,) or not np.all(np.isfinite(joints)):
            raise ValueError(f"unitree: targets.joints must be 29 finite values, got shape {joints.shape}")
        with self._lock:
            if self.phase not in ("hold", "track"):
                self.targets_ignored += 1
                return
            self.client.send(joint_command(joints, self.actuation.kp, self.actuation.kd, mode_machine=self._mode_machine))
            self._last_targets = time.perf_counter()
            self.phase = "track"
            self.targets_sent += 1
        if getattr(targets, "head", None) is not None:
            self._head = np.asarray(targets.head, dtype=np.float64).copy()
        if getattr(targets, "hands", None) is not None:
            self._hands = np.asarray(targets.hands, dtype=np.float64).copy()

    def stats(self) -> dict[str, Any]:
        client = self.client.stats() if self.client is not None else {}
        return {
            "unitree_interface": self.config.interface,
            "unitree_phase": self.phase,
            "unitree_damp_reason": self.damp_reason,
            "unitree_damp_time_s": self.damp_time,
            "unitree_targets_sent": self.targets_sent,
            "unitree_targets_ignored": self.targets_ignored,
            "unitree_startup_ticks": self.startup_ticks,
            "unitree_max_state_age_ms": round(self.max_state_age_ms, 2),
            "unitree_max_tilt_rad": round(self.max_tilt, 3),
            "unitree_states": client.get("states"),
            "unitree_bad_crc": client.get("bad_crc"),
            "unitree_bad_size": client.get("bad_size"),
            "unitree_commands": client.get("commands"),
            "unitree_head_and_hands": "commanded values echoed (not on the low-level interface)",
        }


def from_robot_config(config: Any, actuation: ActuationModel | None = None) -> UnitreeBackend:
    """The `unitree` entry of `BACKENDS`: a robot config carrying `unitree: UnitreeBackendConfig`, or that config itself."""
    cfg = config if isinstance(config, UnitreeBackendConfig) else getattr(config, "unitree", None) or UnitreeBackendConfig()
    return UnitreeBackend(cfg, actuation or MJLAB_ACTUATION)
