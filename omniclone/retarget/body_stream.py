"""Live body-pose stream: the packet a VR body tracker sends, one per tracked instant (versioned, validated).

Version 1, little endian, one UDP datagram or message per packet:

    offset size  field
    0      4     magic b"OCBS"
    4      1     version (1)
    5      1     flags: bit 0 = orientations present
    6      1     joint set: 0 = the canonical key points `omniclone.retarget.skeleton.KEYPOINTS` (16)
    7      1     joint count (16 for joint set 0)
    8      4     sequence number (uint32, wraps)
    12     8     timestamp (float64 seconds, the tracker's clock)
    20     4     valid mask (uint32, bit j = joint j tracked this instant)
    24     12 J  positions float32 (J, 3), metres, world frame z up, floor at z = 0
    ...    16 J  orientations float32 (J, 4) w x y z, only with flag bit 0

Joints not tracked (mask bit clear) may hold anything, NaN included; the retargeter holds their last
value. The orientations are carried for consumers that use them (hands); the body retargeter reads
positions. `decode_body_pose` refuses malformed packets with a `BodyStreamError` naming the field.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from omniclone.retarget.human import HumanFrame
from omniclone.retarget.skeleton import KEYPOINTS

MAGIC = b"OCBS"
VERSION = 1
JOINT_SETS: dict[int, tuple[str, ...]] = {0: KEYPOINTS}
FLAG_ORIENTATIONS = 0x01
_HEADER = struct.Struct("<4sBBBBIdI")
MAX_ABS_POSITION_M = 100.0  # a tracker reports the room, not the planet
UNIT_QUAT_TOLERANCE = 1e-2


class BodyStreamError(ValueError):
    """A body-pose packet that cannot be decoded: names the field and what was expected."""

    def __init__(self, field: str, problem: str, expected: str):
        self.field = field
        super().__init__(f"body pose packet: {field}: {problem} (expected {expected})")


@dataclass(frozen=True)
class BodyPosePacket:
    """One instant of a tracked body, as carried by the stream."""

    seq: int
    timestamp: float
    positions: np.ndarray  # (J, 3) float
    valid: np.ndarray  # (J,) bool
    orientations: np.ndarray | None = None  # (J, 4) w x y z
    joint_set: int = 0

    @property
    def joint_names(self) -> tuple[str, ...]:
        return JOINT_SETS[self.joint_set]

    def to_human_frame(self) -> HumanFrame:
        """The packet as a `HumanFrame` (what `StreamingRetargeter.push` accepts)."""
        return HumanFrame(self.positions.astype(np.float64), self.joint_names, self.valid.copy(),
                          None if self.orientations is None else self.orientations.astype(np.float64))


def encode_body_pose(
    positions: np.ndarray,
    timestamp: float,
    seq: int = 0,
    *,
    valid: np.ndarray | None = None,
    orientations: np.ndarray | None = None,
    joint_set: int = 0,
) -> bytes:
    """Bytes of one packet; positions (J, 3) in the joint set's order (canonical key points by default)."""
    if joint_set not in JOINT_SETS:
        raise BodyStreamError("joint_set", f"{joint_set}", f"one of {sorted(JOINT_SETS)}")
    J = len(JOINT_SETS[joint_set])
    pos = np.asarray(positions, dtype=np.float32)
    if pos.shape != (J, 3):
        raise BodyStreamError("positions", f"shape {pos.shape}", f"({J}, 3)")
    mask = np.ones(J, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    if mask.shape != (J,):
        raise BodyStreamError("valid", f"shape {mask.shape}", f"({J},)")
    if not np.all(np.isfinite(pos[mask])):
        raise BodyStreamError("positions", "non-finite value in a joint marked valid", "finite metres")
    if not np.isfinite(timestamp):
        raise BodyStreamError("timestamp", f"{timestamp}", "finite seconds")
    flags = 0
    payload = [pos.astype("<f4").tobytes()]
    if orientations is not None:
        ori = np.asarray(orientations, dtype=np.float32)
        if ori.shape != (J, 4):
            raise BodyStreamError("orientations", f"shape {ori.shape}", f"({J}, 4) w x y z")
        flags |= FLAG_ORIENTATIONS
        payload.append(ori.astype("<f4").tobytes())
    bits = int(np.sum(mask.astype(np.uint64) << np.arange(J, dtype=np.uint64)))
    header = _HEADER.pack(MAGIC, VERSION, flags, joint_set, J, int(seq) & 0xFFFFFFFF, float(timestamp), bits)
    return header + b"".join(payload)


def decode_body_pose(data: bytes) -> BodyPosePacket:
    """Parse and validate one packet (see the module docstring for the layout)."""
    data = bytes(data)
    if len(data) < _HEADER.size:
        raise BodyStreamError("length", f"{len(data)} bytes", f"at least the {_HEADER.size}-byte header")
    magic, version, flags, joint_set, count, seq, timestamp, bits = _HEADER.unpack_from(data)
    if magic != MAGIC:
        raise BodyStreamError("magic", repr(magic), repr(MAGIC))
    if version != VERSION:
        raise BodyStreamError("version", f"{version}", f"{VERSION} (this OmniClone reads version {VERSION})")
    if joint_set not in JOINT_SETS:
        raise BodyStreamError("joint_set", f"{joint_set}", f"one of {sorted(JOINT_SETS)}")
    J = len(JOINT_SETS[joint_set])
    if count != J:
        raise BodyStreamError("joint_count", f"{count}", f"{J} for joint set {joint_set}")
    if flags & ~FLAG_ORIENTATIONS:
        raise BodyStreamError("flags", f"0x{flags:02x}", "only bit 0 (orientations) in version 1")
    has_ori = bool(flags & FLAG_ORIENTATIONS)
    expected = _HEADER.size + 12 * J + (16 * J if has_ori else 0)
    if len(data) != expected:
        raise BodyStreamError("length", f"{len(data)} bytes", f"{expected} bytes for {J} joints{' with orientations' if has_ori else ''}")
    if not np.isfinite(timestamp):
        raise BodyStreamError("timestamp", f"{timestamp}", "finite seconds")
    if bits >> J:
        raise BodyStreamError("valid", f"mask 0x{bits:x} has bits beyond joint {J - 1}", f"a {J}-bit mask")
    valid = ((bits >> np.arange(J)) & 1).astype(bool)
    positions = np.frombuffer(data, dtype="<f4", count=3 * J, offset=_HEADER.size).reshape(J, 3).astype(np.float64)
    tracked = positions[valid]
    if not np.all(np.isfinite(tracked)):
        raise BodyStreamError("positions", "non-finite value in a joint marked valid", "finite metres")
    if tracked.size and np.abs(tracked).max() > MAX_ABS_POSITION_M:
        raise BodyStreamError("positions", f"|value| up to {np.abs(tracked).max():.1f} m", f"within {MAX_ABS_POSITION_M:g} m of the origin")
    orientations = None
    if has_ori:
        orientations = np.frombuffer(data, dtype="<f4", count=4 * J, offset=_HEADER.size + 12 * J).reshape(J, 4).astype(np.float64)
        norms = np.linalg.norm(orientations[valid], axis=1)
        if norms.size and (not np.all(np.isfinite(norms)) or np.abs(norms - 1.0).max() > UNIT_QUAT_TOLERANCE):
            raise BodyStreamError("orientations", "a tracked joint's quaternion is not unit", f"|q| within {UNIT_QUAT_TOLERANCE} of 1")
        orientations[valid] /= norms[:, None]
    return BodyPosePacket(int(seq), float(timestamp), positions, valid, orientations, joint_set)
