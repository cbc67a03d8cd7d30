"""Kinematics of the G1: the Pinocchio model built from mjlab's MJCF, and batched forward kinematics.

`G1Kinematics.fk` evaluates many configurations at once with numpy (one pass down the
kinematic tree, each step vectorised over the batch). Its tree — parent links, fixed
placements and joint axes — is read from the Pinocchio model, so it and Pinocchio
(used for IK) describe one robot, the MJCF MuJoCo simulates.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from omniclone import rotations as rot
from omniclone.embodiment.assets import g1_mjcf_path
from omniclone.embodiment.bodies import BODY_INDEX, BODY_NAMES
from omniclone.embodiment.g1 import JOINT_NAMES, NUM_JOINTS


@dataclass(frozen=True)
class _Link:
    parent: int  # index into BODY_NAMES, -1 for the root
    offset_pos: np.ndarray  # (3,) joint origin in the parent link frame
    offset_rot: np.ndarray  # (3, 3)
    offset_quat: np.ndarray  # (4,) wxyz of offset_rot
    offset_times_axis: np.ndarray  # (4,) offset_quat * (0, e_axis): the sin(q/2) part of the local rotation
    joint: int  # index into JOINT_NAMES, -1 for the root


def build_pinocchio_model():
    """Pinocchio model of the G1 (free-flyer root + 29 revolute joints) from mjlab's MJCF."""
    import pinocchio as pin

    model = pin.buildModelFromMJCF(str(g1_mjcf_path()))
    if model.nq != 7 + NUM_JOINTS:
        raise ValueError(f"{g1_mjcf_path()}: Pinocchio built nq={model.nq}, expected {7 + NUM_JOINTS}")
    return model


class G1Kinematics:
    """Forward kinematics of the G1 for batches of (root pose, 29 joint angles)."""

    def __init__(self) -> None:
        import pinocchio as pin

        self.pin = pin
        self.model = build_pinocchio_model()
        self.data = self.model.createData()
        names = [self.model.names[i] for i in range(self.model.njoints)]
        # Pinocchio joint index of each of our joints, and the q index of its angle.
        self._pin_joint = {name: names.index(name) for name in JOINT_NAMES}
        self._q_index = np.array([self.model.joints[self._pin_joint[n]].idx_q for n in JOINT_NAMES])
        self._v_index = np.array([self.model.joints[self._pin_joint[n]].idx_v for n in JOINT_NAMES])
        self._links = self._read_tree(pin)
        self._order = list(range(len(BODY_NAMES)))  # MJCF order is already topological

    def _read_tree(self, pin) -> list[_Link]:
        model = self.model
        body_frames = {f.name: f for f in model.frames if f.type == pin.FrameType.BODY}
        joint_to_body: dict[int, int] = {}
        links: list[_Link] = []
        for b, body in enumerate(BODY_NAMES):
            frame = body_frames[body]
            if not np.allclose(frame.placement.homogeneous, np.eye(4)):
                raise ValueError(f"body {body}: frame offset from its joint is not identity; FK assumes it is")
            jid = frame.parentJoint
            joint_to_body[jid] = b
            jmodel = model.joints[jid]
            short = jmodel.shortname()
            if short == "JointModelFreeFlyer":
                links.append(_Link(-1, np.zeros(3), np.eye(3), np.array([1.0, 0, 0, 0]), np.zeros(4), -1))
                continue
            placement = model.jointPlacements[jid]
            parent_body = joint_to_body[model.parents[jid]]
            axis_map = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
            if short not in axis_map:
                raise ValueError(f"joint {model.names[jid]}: unsupported Pinocchio joint type {short}")
            axis_quat = np.zeros(4)
            axis_quat[1 + axis_map[short]] = 1.0
            offset_quat = rot.matrix_to_quat(placement.rotation)
            joint = JOINT_NAMES.index(model.names[jid])
            links.append(
                _Link(
                    parent_body,
                    placement.translation.copy(),
                    placement.rotation.copy(),
                    offset_quat,
                    rot.quat_mul(offset_quat, axis_quat),
                    joint,
                )
            )
        return links

    # -- Pinocchio configuration vector <-> (root pose, joints) ---------------------------------

    def to_pinocchio_q(self, root_pos: np.ndarray, root_quat: np.ndarray, joint_pos: np.ndarray) -> np.ndarray:
        """Pinocchio q (root xyz, root quat **x y z w**, joints in Pinocchio order) for one configuration."""
        q = np.zeros(self.model.nq)
        q[0:3] = root_pos
        q[3:7] = rot.wxyz_to_xyzw(rot.quat_normalize(np.asarray(root_quat, dtype=np.float64)))
        q[self._q_index] = joint_pos
        return q

    def from_pinocchio_q(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(root_pos, root_quat wxyz, joint_pos SDK order) from a Pinocchio configuration."""
        return q[0:3].copy(), rot.xyzw_to_wxyz(q[3:7]), q[self._q_index].copy()

    @property
    def velocity_indices(self) -> np.ndarray:
        """Pinocchio v indices of the 29 joints in SDK order (for Jacobian columns)."""
        return self._v_index

    def pinocchio_fk(self, root_pos, root_quat, joint_pos) -> tuple[np.ndarray, np.ndarray]:
        """One configuration through Pinocchio itself: (30, 3) positions and (30, 4) wxyz orientations."""
        pin = self.pin
        q = self.to_pinocchio_q(root_pos, root_quat, joint_pos)
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        pos = np.zeros((len(BODY_NAMES), 3))
        quat = np.zeros((len(BODY_NAMES), 4))
        for b, body in enumerate(BODY_NAMES):
            placement = self.data.oMf[self.model.getFrameId(body, pin.FrameType.BODY)]
            pos[b] = placement.translation
            quat[b] = rot.matrix_to_quat(placement.rotation)
        return pos, quat

    # -- Batched FK ------------------------------------------------------------------------------

    def fk(
        self,
        root_pos: np.ndarray,
        root_quat: np.ndarray,
        joint_pos: np.ndarray,
        bodies: tuple[str, ...] | list[str] | None = None,
        *,
        as_matrix: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """World poses of named links for a batch of configurations.

        root_pos (…, 3), root_quat (…, 4) wxyz, joint_pos (…, 29) in SDK order.
        Returns positions (…, n, 3) and orientations (…, n, 4) wxyz — or (…, n, 3, 3)
        rotation matrices with `as_matrix` — for `bodies` (default: all 30, model order).
        """
        root_pos = np.asarray(root_pos, dtype=np.float64)
        root_quat = np.asarray(root_quat, dtype=np.float64)
        joint_pos = np.asarray(joint_pos, dtype=np.float64)
        if joint_pos.shape[-1] != NUM_JOINTS:
            raise ValueError(f"joint_pos: expected last dimension {NUM_JOINTS}, got shape {joint_pos.shape}")
        batch = np.broadcast_shapes(root_pos.shape[:-1], root_quat.shape[:-1], joint_pos.shape[:-1])
        n = int(np.prod(batch)) if batch else 1
        rp = np.broadcast_to(root_pos, batch + (3,)).reshape(n, 3)
        rq = np.broadcast_to(root_quat, batch + (4,)).reshape(n, 4)
        q = np.broadcast_to(joint_pos, batch + (NUM_JOINTS,)).reshape(n, NUM_JOINTS)

        wanted = list(BODY_NAMES) if bodies is None else list(bodies)
        needed = self._ancestors([BODY_INDEX[b] for b in wanted])
        # Structure of arrays: each quaternion / position component is one contiguous (n,) array.
        Q: dict[int, tuple[np.ndarray, ...]] = {}
        P: dict[int, tuple[np.ndarray, ...]] = {}
        half = 0.5 * q.T
        cos_h = np.cos(half)
        sin_h = np.sin(half)
        for b in self._order:
            if b not in needed:
                continue
            link = self._links[b]
            if link.parent < 0:
                unit = rot.quat_normalize(rq)
                Q[b] = tuple(np.ascontiguousarray(unit[:, k]) for k in range(4))
                P[b] = tuple(np.ascontiguousarray(rp[:, k]) for k in range(3))
                continue
            pw, px, py, pz = Q[link.parent]
            ox, oy, oz = link.offset_pos
            # Joint origin: parent position + parent rotation applied to the fixed offset.
            tx = 2.0 * (py * oz - pz * oy)
            ty = 2.0 * (pz * ox - px * oz)
            tz = 2.0 * (px * oy - py * ox)
            ppx, ppy, ppz = P[link.parent]
            P[b] = (
                ppx + ox + pw * tx + (py * tz - pz * ty),
                ppy + oy + pw * ty + (pz * tx - px * tz),
                ppz + oz + pw * tz + (px * ty - py * tx),
            )
            # Local rotation offset * axis(q) = cos(q/2) offset + sin(q/2) (offset * e_axis).
            c = cos_h[link.joint]
            s = sin_h[link.joint]
            a, e = link.offset_quat, link.offset_times_axis
            lw = c * a[0] + s * e[0]
            lx = c * a[1] + s * e[1]
            ly = c * a[2] + s * e[2]
            lz = c * a[3] + s * e[3]
            Q[b] = (
                pw * lw - px * lx - py * ly - pz * lz,
                pw * lx + px * lw + py * lz - pz * ly,
                pw * ly - px * lz + py * lw + pz * lx,
                pw * lz + px * ly - py * lx + pz * lw,
            )
        ids = [BODY_INDEX[b] for b in wanted]
        out_pos = np.empty((n, len(ids), 3))
        out_quat = np.empty((n, len(ids), 4))
        for k, b in enumerate(ids):
            for c_ in range(3):
                out_pos[:, k, c_] = P[b][c_]
            for c_ in range(4):
                out_quat[:, k, c_] = Q[b][c_]
        out_pos = out_pos.reshape(batch + (len(ids), 3))
        out_quat = out_quat.reshape(batch + (len(ids), 4))
        if as_matrix:
            return out_pos, rot.quat_to_matrix(out_quat)
        return out_pos, out_quat

    def _ancestors(self, indices: list[int]) -> set[int]:
        needed: set[int] = set()
        for b in indices:
            while b >= 0 and b not in needed:
                needed.add(b)
                b = self._links[b].parent
        return needed


@lru_cache(maxsize=1)
def g1_kinematics() -> G1Kinematics:
    """The process-wide G1 kinematics (building the Pinocchio model takes ~0.1 s)."""
    return G1Kinematics()
