"""LeRobot plugin for OmniClone: importing it registers `omniclone_g1` and `omniclone_teleop`.

LeRobot's CLIs (`lerobot-record`, `lerobot-replay`, `lerobot-teleoperate`, `lerobot-train`, ...)
import this package by its distribution name before parsing `--robot.type=omniclone_g1` /
`--teleop.type=omniclone_teleop`; the types themselves live in `omniclone.collect`.
"""

from omniclone.collect import OmniCloneG1, OmniCloneG1Config, OmniCloneTeleop, OmniCloneTeleopConfig

__all__ = ["OmniCloneG1", "OmniCloneG1Config", "OmniCloneTeleop", "OmniCloneTeleopConfig"]
