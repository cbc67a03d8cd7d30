"""Reference motions for the G1: `MotionClip`, `ReferenceFrame`, file formats, statistics."""

from omniclone.motion.clip import MotionClip, concatenate
from omniclone.motion.frame import ReferenceFrame
from omniclone.motion.io import FORMATS, detect_format, load_motion, save_motion
from omniclone.motion.stats import MotionStats, format_stats, motion_stats
from omniclone.motion.validate import LimitReport, MotionFormatError, MotionWarning

__all__ = [
    "FORMATS",
    "LimitReport",
    "MotionClip",
    "MotionFormatError",
    "MotionStats",
    "MotionWarning",
    "ReferenceFrame",
    "concatenate",
    "detect_format",
    "format_stats",
    "load_motion",
    "motion_stats",
    "save_motion",
]
