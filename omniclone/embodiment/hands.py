"""The two Inspire RH56 dexterous hands (6 actuated DoF each) mounted on the G1's wrists, as data.

Hand joints are actuator positions, not link angles: each is a closure fraction in [0, 1]
(0 = fully open, 1 = fully closed), the hand firmware's own 0..1000 angle register mapped as
closure = 1 - register / 1000. Order per hand: pinky, ring, middle, index, thumb bend, thumb
rotation (the register order of the Inspire RH56 series); left hand first, then right.
"""

from __future__ import annotations

import numpy as np

HAND_ACTUATORS: tuple[str, ...] = ("pinky", "ring", "middle", "index", "thumb_bend", "thumb_rotation")
HAND_JOINT_NAMES: tuple[str, ...] = tuple(f"{side}_hand_{a}" for side in ("left", "right") for a in HAND_ACTUATORS)
NUM_HAND_JOINTS: int = len(HAND_JOINT_NAMES)  # 12

HAND_LOWER: np.ndarray = np.zeros(NUM_HAND_JOINTS)
HAND_UPPER: np.ndarray = np.ones(NUM_HAND_JOINTS)
HAND_DEFAULT: np.ndarray = np.zeros(NUM_HAND_JOINTS)  # open hands
HAND_REGISTER_FULL_SCALE: int = 1000
# Joint angle (rad) of each actuated joint at closure 1, per HAND_ACTUATORS entry: the four finger
# proximal joints, the thumb bend and the thumb rotation (the RH56DFX ranges, as in MuJoCo Menagerie's
# inspire_hand). The closure <-> angle map is linear: angle = closure * closed angle.
HAND_CLOSED_ANGLE_PER_HAND: tuple[float, ...] = (1.62, 1.62, 1.62, 1.62, 0.68, 1.30)
HAND_CLOSED_ANGLE: np.ndarray = np.tile(np.array(HAND_CLOSED_ANGLE_PER_HAND), 2)

for _arr in (HAND_LOWER, HAND_UPPER, HAND_DEFAULT, HAND_CLOSED_ANGLE):
    _arr.setflags(write=False)


def closure_to_register(closure: np.ndarray) -> np.ndarray:
    """Closure fractions (12,) to the Inspire angle registers (0 = closed, 1000 = open)."""
    return np.rint((1.0 - np.clip(closure, 0.0, 1.0)) * HAND_REGISTER_FULL_SCALE).astype(np.int64)


def register_to_closure(register: np.ndarray) -> np.ndarray:
    """Inspire angle registers to closure fractions."""
    return 1.0 - np.clip(np.asarray(register, dtype=np.float64), 0, HAND_REGISTER_FULL_SCALE) / HAND_REGISTER_FULL_SCALE


def closure_to_angle(closure: np.ndarray) -> np.ndarray:
    """Closure fractions (12,) to the actuated joint angles (rad) of the simulated hands (clipped to [0, 1])."""
    return np.clip(closure, 0.0, 1.0) * HAND_CLOSED_ANGLE


def angle_to_closure(angle: np.ndarray) -> np.ndarray:
    """Actuated joint angles (12,) of the simulated hands to closure fractions (not clipped: contact may overshoot)."""
    return np.asarray(angle, dtype=np.float64) / HAND_CLOSED_ANGLE
