"""LeRobot plugin for OmniClone: importing it registers `omniclone_g1` and `omniclone_teleop`.

LeRobot's CLIs (`lerobot-record`, `lerobot-replay`, `lerobot-teleoperate`, `lerobot-train`, ...)
import this package by its distribution name before parsing `--robot.type=omniclone_g1` /
`--teleop.type=omniclone_teleop`; the types themselves live in `omniclone.collect`. It also registers the
`udp` frame source of `omniclone_teleop` (`omniclone.teleop.udp_frame_source`), which `collect` cannot
import itself: `collect` imports nothing from `teleop`.
"""

from omniclone.collect import OmniCloneG1, OmniCloneG1Config, OmniCloneTeleop, OmniCloneTeleopConfig
from omniclone.teleop import udp_frame_source  # noqa: F401  (registers frame source "udp")

__all__ = ["OmniCloneG1", "OmniCloneG1Config", "OmniCloneTeleop", "OmniCloneTeleopConfig"]
