"""LeRobot integration: the `omniclone_g1` robot, the `omniclone_teleop` teleoperator, 50 Hz
synchronised recording (camera interpolation, crash-safe episodes, GR00T modality), upload and replay.

Importing this package registers both types with LeRobot; the plugin distribution
`lerobot_robot_omniclone` imports it so LeRobot's CLIs find them. It also makes setup errors
(`errors.RecordingError`) show as one line in those CLIs.
"""

from omniclone.collect.errors import install_excepthook

from omniclone.collect.config_omniclone_g1 import OmniCloneG1Config
from omniclone.collect.config_omniclone_teleop import OmniCloneTeleopConfig
from omniclone.collect.omniclone_g1 import OmniCloneG1
from omniclone.collect.omniclone_teleop import OmniCloneTeleop

install_excepthook()

__all__ = ["OmniCloneG1", "OmniCloneG1Config", "OmniCloneTeleop", "OmniCloneTeleopConfig"]
