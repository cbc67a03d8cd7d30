"""Small builders shared by tests: clips with known motion, random valid configurations."""

from __future__ import annotations

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT, joint_limits
from omniclone.motion import MotionClip


def random_configurations(rng: np.random.Generator, n: int, margin: float = 0.0):
    """n random (root_pos, root_quat, joint_pos) within the joint limits."""
    lim = joint_limits()
    span = lim.upper - lim.lower
    joint_pos = rng.uniform(lim.lower + margin * span, lim.upper - margin * span, size=(n, 29))
    root_pos = rng.normal(size=(n, 3)) + np.array([0.0, 0.0, 1.0])
    root_quat = rot.quat_normalize(rng.normal(size=(n, 4)))
    return root_pos, root_quat, joint_pos


def swaying_clip(seconds: float = 2.0, fps: float = 50.0, speed: float = 0.5, yaw_rate: float = 0.3) -> MotionClip:
    """Walking-like clip with known closed-form root velocity and yaw rate, joints oscillating about the default pose."""
    t = np.arange(int(round(seconds * fps)) + 1) / fps
    root_pos = np.stack([speed * t, 0.02 * np.sin(2 * np.pi * t), DEFAULT_ROOT_HEIGHT + 0.01 * np.sin(4 * np.pi * t)], axis=1)
    root_quat = rot.yaw_to_quat(yaw_rate * t)
    joint_pos = DEFAULT_JOINT_POS + 0.2 * np.sin(2 * np.pi * t)[:, None] * np.linspace(0.2, 1.0, 29)[None]
    return MotionClip(fps=fps, root_pos=root_pos, root_quat=root_quat, joint_pos=joint_pos, name="sway")


def interruptible() -> None:
    """`preexec_fn` of a child that a test stops with Ctrl-C (SIGINT): a shell starts background jobs with SIGINT
    ignored and children inherit that, so Python would install no KeyboardInterrupt handler in the child."""
    import signal

    signal.signal(signal.SIGINT, signal.default_int_handler)

