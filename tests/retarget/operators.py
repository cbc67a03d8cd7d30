"""Operators of other sizes and proportions performing the same motion (the same BVH joint rotations)."""

from __future__ import annotations

import numpy as np

from omniclone.retarget.bvh import Bvh
from omniclone.retarget.human import HumanMotion, human_motion_from_bvh


def _in_legs(bvh: Bvh, i: int) -> bool:
    """Joint i lies on a leg (it or an ancestor is named like an up-leg / hip joint)."""
    while i >= 0:
        name = bvh.joints[i].name
        if any(tag in name for tag in ("UpLeg", "HipJoint", "LeftHip", "RightHip")):
            return True
        i = bvh.joints[i].parent
    return False


def operator(bvh: Bvh, height_m: float, leg_proportion: float = 1.0) -> HumanMotion:
    """The motion of `bvh` performed by someone `height_m` tall whose legs are `leg_proportion` x as long relative
    to the rest of the body, standing where the original actor stood at the first frame."""
    original = human_motion_from_bvh(bvh)
    legs = np.array([_in_legs(bvh, i) for i in range(len(bvh.joints))])
    offsets = np.array([j.offset for j in bvh.joints])

    def build(body_factor: float) -> HumanMotion:
        f = np.where(legs, body_factor * leg_proportion, body_factor)[:, None]
        return human_motion_from_bvh(bvh.with_offsets(offsets * f, root_translation_scale=body_factor * leg_proportion),
                                     units=original.meta["metres_per_unit"])

    factor = 1.0
    for _ in range(3):  # the estimated height is affine in the factor: a few fixed-point steps converge
        human = build(factor)
        factor *= height_m / human.standing_height()
    human = build(factor)
    k0, kh = original.keypoints()[0], human.keypoints()[0]
    shift = np.zeros(3)
    shift[:2] = 0.5 * (k0[0, :2] + k0[1, :2]) - 0.5 * (kh[0, :2] + kh[1, :2])
    return HumanMotion(human.fps, human.joint_names, human.positions + shift, human.skeleton, human.name, human.source, human.meta)
