"""Configuration of the `unitree` back-end (importable without loading DDS: the robot config nests it)."""

from __future__ import annotations

from dataclasses import dataclass

DAMPING_KD: float = 8.0  # N m s / rad on every joint in damping mode


@dataclass
class UnitreeBackendConfig:
    # Network interface facing the robot ("lo" for `omniclone sim-bridge` on this machine).
    interface: str = "lo"
    dds_domain_id: int = 0
    # Seconds to wait for the first rt/lowstate at connect.
    connect_timeout_s: float = 5.0
    # Start-up: seconds to move from the current pose to the default pose (minimum-jerk).
    startup_s: float = 3.0
    # Damping when no valid rt/lowstate arrived for this long.
    state_timeout_s: float = 0.1
    # Damping when tracking and the control loop sent no targets for this long.
    targets_timeout_s: float = 0.1
    # Damping when the pelvis tilts further than this from vertical (rad): the robot is falling.
    max_tilt_rad: float = 1.0
    damping_kd: float = DAMPING_KD
    # Refuse to start while another process publishes rt/lowcmd (the robot's own controller).
    require_exclusive: bool = True
    # Send damping on Ctrl-C before the program's own handler runs (main thread only).
    damp_on_sigint: bool = True

    def __post_init__(self) -> None:
        for name in ("connect_timeout_s", "state_timeout_s", "targets_timeout_s", "max_tilt_rad", "damping_kd"):
            if not getattr(self, name) > 0:
                raise ValueError(f"unitree.{name} must be positive, got {getattr(self, name)}")
        if self.startup_s < 0:
            raise ValueError(f"unitree.startup_s must be >= 0, got {self.startup_s}")
