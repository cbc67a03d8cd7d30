"""World poses of the G1's 30 links at one configuration, from MuJoCo's forward kinematics of the G1 MJCF.

The streaming retargeter needs every link's pose each frame (the floor correction, the reference's body poses
and velocities), and its IK the tracked links' poses each iteration: one `mj_kinematics` call and a few array
reads, where reading Pinocchio frames costs a Python-level call or two each. Pinocchio's model (the IK's) is built
from the same MJCF: both give the same poses, to rounding.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from omniclone.embodiment.assets import g1_mjcf_path
from omniclone.embodiment.bodies import BODY_NAMES
from omniclone.embodiment.g1 import JOINT_NAMES


@lru_cache(maxsize=1)
def g1_mj_model() -> "mujoco.MjModel":  # noqa: F821 (mujoco is imported lazily)
    """The G1 MJCF as a MuJoCo model, loaded once (read-only here: each user owns its `MjData`)."""
    import mujoco

    return mujoco.MjModel.from_xml_path(str(g1_mjcf_path()))


class LinkPoses:
    """Forward kinematics of one configuration at a time; one instance per thread (it owns MuJoCo data)."""

    def __init__(self) -> None:
        import mujoco

        model = g1_mj_model()
        bodies = tuple(model.body(i).name for i in range(1, model.nbody))
        joints = tuple(model.joint(i).name for i in range(1, model.njnt))
        if bodies != BODY_NAMES or joints != JOINT_NAMES or model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or model.nq != 7 + len(JOINT_NAMES):
            raise ValueError(f"{g1_mjcf_path()}: expected a free root, then the bodies of BODY_NAMES and the joints of JOINT_NAMES in order")
        self._mujoco = mujoco
        self._model = model
        self._data = mujoco.MjData(model)

    @property
    def positions(self) -> np.ndarray:
        """(31, 3) world positions of the world body (row 0) and the links (rows 1.. in `BODY_NAMES` order) at the
        last configuration: MuJoCo's own array, overwritten by the next call."""
        return self._data.xpos

    @property
    def matrices(self) -> np.ndarray:
        """(31, 9) row-major rotation matrices, rows as `positions`: MuJoCo's own array, overwritten by the next call."""
        return self._data.xmat

    def forward(self, qpos: np.ndarray) -> None:
        """Forward kinematics at a MuJoCo configuration (root x y z, quaternion w x y z, 29 joints in SDK order),
        read from `positions` and `matrices`."""
        self._data.qpos[:] = qpos
        self._mujoco.mj_kinematics(self._model, self._data)

    def __call__(self, root_pos: np.ndarray, root_quat: np.ndarray, joint_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (30, 3), orientations (30, 4, w x y z, w >= 0) and rotation matrices (30, 3, 3) of the links in
        `BODY_NAMES` order, for a root pose (world, w x y z) and 29 joint angles (SDK order)."""
        data = self._data
        qpos = data.qpos
        qpos[0:3] = root_pos
        qpos[3:7] = root_quat  # mj_kinematics normalises it
        qpos[7:] = joint_pos
        self._mujoco.mj_kinematics(self._model, data)
        quat = data.xquat[1:]
        quat = np.where(quat[:, :1] < 0.0, -quat, quat)
        return data.xpos[1:].copy(), quat, data.xmat[1:].reshape(-1, 3, 3).copy()
