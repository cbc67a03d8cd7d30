"""LeRobot plugin for OmniClone: importing it registers `omniclone_g1` and `omniclone_teleop`.

LeRobot's CLIs (`lerobot-record`, `lerobot-replay`, `lerobot-teleoperate`, `lerobot-train`, ...)
import this package by its distribution name before parsing `--robot.type=omniclone_g1` /
`--teleop.type=omniclone_teleop`; the types themselves live in `omniclone.collect`. It also registers the
`udp` frame source of `omniclone_teleop` (`omniclone.teleop.udp_frame_source`), which `collect` cannot
import itself: `collect` imports nothing from `teleop`. And it installs crash-safe recording of `omniclone_g1`
datasets (`omniclone.collect.durable.install`: `LeRobotDataset.create`/`.resume` of `omniclone_g1` datasets get
storage checks and atomic episodes; other robots' datasets are left alone), the hook of `lerobot-record`.
"""

from omniclone.collect import OmniCloneG1, OmniCloneG1Config, OmniCloneTeleop, OmniCloneTeleopConfig, durable
from omniclone.teleop import udp_frame_source  # noqa: F401  (registers frame source "udp")

durable.install()

__all__ = ["OmniCloneG1", "OmniCloneG1Config", "OmniCloneTeleop", "OmniCloneTeleopConfig"]
