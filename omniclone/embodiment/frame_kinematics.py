"""Body poses of one configuration by MuJoCo's kinematics: ~15 us, where the batched numpy FK
(`kinematics.G1Kinematics.fk`) costs ~1.1 ms per call whatever the batch (it is built for thousands)."""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from omniclone.embodiment.bodies import BODY_NAMES
from omniclone.embodiment.g1 import JOINT_NAMES, ROOT_JOINT_NAME
from omniclone.embodiment.scene import SceneOptions, build_g1_model

if TYPE_CHECKING:
    from omniclone.motion.frame import ReferenceFrame


class FrameKinematics:
    """Body poses of one configuration with MuJoCo's kinematics; one instance per thread (it owns an MjData)."""

    def __init__(self) -> None:
        self.model = build_g1_model(SceneOptions(with_head=False, with_floor_texture=False))
        self.data = mujoco.MjData(self.model)
        root = self.model.joint(ROOT_JOINT_NAME)
        self._root = int(root.qposadr[0])
        self._joints = np.array([self.model.joint(n).qposadr[0] for n in JOINT_NAMES])
        self._bodies = np.array([self.model.body(n).id for n in BODY_NAMES])

    def body_poses(self, root_pos: np.ndarray, root_quat: np.ndarray, joint_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(30, 3) positions and (30, 4) wxyz orientations of BODY_NAMES, world frame."""
        q = self.data.qpos
        q[self._root : self._root + 3] = root_pos
        q[self._root + 3 : self._root + 7] = root_quat
        q[self._joints] = joint_pos
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.xpos[self._bodies].copy(), self.data.xquat[self._bodies].copy()

    def fill_bodies(self, frame: ReferenceFrame) -> ReferenceFrame:
        """The frame with body poses computed from its root pose and joints (in place)."""
        frame.body_pos, frame.body_quat = self.body_poses(frame.root_pos, frame.root_quat, frame.joint_pos)
        return frame

    def body_parents(self) -> np.ndarray:
        """Index into BODY_NAMES of each body's parent link in the MJCF tree (-1 for the pelvis, a child of the world)."""
        index = {int(b): i for i, b in enumerate(self._bodies)}
        return np.array([index.get(int(self.model.body_parentid[b]), -1) for b in self._bodies], dtype=np.int64)


_per_thread = threading.local()


def thread_frame_kinematics() -> FrameKinematics:
    """This thread's own `FrameKinematics` (an MjData must not be shared between threads)."""
    kin = getattr(_per_thread, "kinematics", None)
    if kin is None:
        kin = _per_thread.kinematics = FrameKinematics()
    return kin
