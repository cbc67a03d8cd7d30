"""The teleoperation wire format: one reference frame per UDP datagram, versioned, compact, validated.

Version 1, little-endian:

    header, 48 bytes
      magic       2s   b"OC"
      version     u8   1
      kind        u8   1 = reference frame
      flags       u16  optional blocks present (FLAG_*) and FLAG_MAC
      hand_dof    u8   number of hand commands, 0..MAX_HAND_DOF
      reserved    u8   0
      session     u32  random per sender process
      clock_id    u32  the sender's monotonic clock domain (clock.clock_domain_id)
      sequence    u64  strictly increasing (senders start at their wall-clock microseconds)
      t_capture   i64  ns on the sender's monotonic clock: when the mocap frame was captured
      d_retarget  u32  ns from capture to the retargeted frame
      d_send      u32  ns from the retargeted frame to encoding for the wire
      ref_time    f64  the reference's own time (s)
    payload, float32
      root_pos 3, root_quat 4 (w x y z), joint_pos 29 (SDK order)      always
      joint_vel 29, root_lin_vel 3, root_ang_vel 3 (world frame)       FLAG_VELOCITIES
      body_pos 30x3, body_quat 30x4 (BODY_NAMES order)                 FLAG_BODIES
      head_pos 2 (yaw, pitch)                                          FLAG_HEAD
      hand_pos hand_dof                                                FLAG_HAND
    tag, 16 bytes: HMAC-SHA256 of all bytes before it, truncated       FLAG_MAC

Everything on the robot side is validated here: size, magic, version, flags, the tag, finite
values and physical ranges. A failure raises `WireError` naming the reason the receiver counts.
The largest packet (all blocks, 12 hand commands, tag) is 1244 bytes: one Ethernet frame.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from omniclone.embodiment import head as H
from omniclone.embodiment.bodies import NUM_BODIES
from omniclone.embodiment.g1 import NUM_JOINTS, joint_limits
from omniclone.motion.frame import ReferenceFrame

MAGIC: bytes = b"OC"
VERSION: int = 1
KIND_REFERENCE_FRAME: int = 1

FLAG_VELOCITIES: int = 1 << 0
FLAG_BODIES: int = 1 << 1
FLAG_HEAD: int = 1 << 2
FLAG_HAND: int = 1 << 3
FLAG_MAC: int = 1 << 7
KNOWN_FLAGS: int = FLAG_VELOCITIES | FLAG_BODIES | FLAG_HEAD | FLAG_HAND | FLAG_MAC

HEADER = struct.Struct("<2sBBHBBIIQqIId")
TAG_BYTES: int = 16
MAX_HAND_DOF: int = 32
MAX_PACKET_BYTES: int = HEADER.size + 4 * (7 + 2 * NUM_JOINTS + 6 + 7 * NUM_BODIES + 2 + MAX_HAND_DOF) + TAG_BYTES

# Ranges a real reference stays within; anything beyond is garbage or a broken sender.
ROOT_POS_LIMIT_M: float = 1000.0
QUAT_NORM_TOLERANCE: float = 0.05  # |q| must be within 1 +- this (then it is renormalised)
JOINT_RANGE_TOLERANCE_RAD: float = 0.2  # beyond the MJCF limits by more is rejected; less is clamped
HEAD_RANGE_TOLERANCE_RAD: float = 0.2
JOINT_VEL_LIMIT: float = 200.0  # rad/s
ROOT_LIN_VEL_LIMIT: float = 50.0  # m/s
ROOT_ANG_VEL_LIMIT: float = 100.0  # rad/s
HAND_LIMIT: float = 10.0  # rad or normalised command, either way far below this

# The reasons a packet is refused, each counted on its own by the receiver.
REASONS: tuple[str, ...] = ("size", "magic", "version", "kind", "flags", "bad_tag", "unauthenticated", "nonfinite", "range")

_BASE = 3 + 4 + NUM_JOINTS
_VELOCITIES = NUM_JOINTS + 3 + 3
_BODIES = NUM_BODIES * 7


class WireError(ValueError):
    """A packet that is refused; `reason` is one of REASONS."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(f"{reason}: {message}")
        self.reason = reason


@dataclass(frozen=True)
class PacketMeta:
    """Who sent a frame, its place in the stream, and the sender's clock stamps (monotonic ns)."""

    session: int
    clock_id: int
    sequence: int
    t_capture_ns: int
    t_retargeted_ns: int
    t_sent_ns: int


@dataclass
class Packet:
    """A decoded, validated packet."""

    meta: PacketMeta
    frame: ReferenceFrame
    has_velocities: bool  # False: the frame's velocities are zeros for the receiver to estimate
    authenticated: bool
    size: int


def payload_floats(flags: int, hand_dof: int) -> int:
    n = _BASE
    if flags & FLAG_VELOCITIES:
        n += _VELOCITIES
    if flags & FLAG_BODIES:
        n += _BODIES
    if flags & FLAG_HEAD:
        n += 2
    if flags & FLAG_HAND:
        n += hand_dof
    return n


def packet_size(flags: int, hand_dof: int = 0) -> int:
    """Exact size in bytes of a packet with these blocks."""
    return HEADER.size + 4 * payload_floats(flags, hand_dof) + (TAG_BYTES if flags & FLAG_MAC else 0)


def _tag(key: bytes, data: bytes | memoryview) -> bytes:
    return hmac.new(key, data, hashlib.sha256).digest()[:TAG_BYTES]


def _u32(ns: int) -> int:
    return min(max(int(ns), 0), 0xFFFFFFFF)


def encode(
    frame: ReferenceFrame,
    meta: PacketMeta,
    *,
    key: bytes | None = None,
    velocities: bool = True,
    bodies: bool = True,
) -> bytes:
    """One packet for `frame`; signed when `key` is given. Body poses go only when the frame has them."""
    parts = [frame.root_pos, frame.root_quat, frame.joint_pos]
    flags = 0
    if velocities:
        flags |= FLAG_VELOCITIES
        parts += [frame.joint_vel, frame.root_lin_vel, frame.root_ang_vel]
    if bodies and frame.body_pos is not None and frame.body_quat is not None:
        flags |= FLAG_BODIES
        parts += [np.ravel(frame.body_pos), np.ravel(frame.body_quat)]
    if frame.head_pos is not None:
        flags |= FLAG_HEAD
        parts.append(frame.head_pos)
    hand_dof = 0
    if frame.hand_pos is not None:
        hand_dof = int(np.size(frame.hand_pos))
        if hand_dof > MAX_HAND_DOF:
            raise ValueError(f"hand_pos has {hand_dof} values, the wire carries at most {MAX_HAND_DOF}")
        flags |= FLAG_HAND
        parts.append(np.ravel(frame.hand_pos))
    if key is not None:
        flags |= FLAG_MAC
    payload = np.concatenate([np.ravel(np.asarray(p, dtype=np.float64)) for p in parts]).astype("<f4")
    if payload.size != payload_floats(flags, hand_dof):
        raise ValueError(f"frame arrays have the wrong sizes: {payload.size} floats, expected {payload_floats(flags, hand_dof)}")
    header = HEADER.pack(
        MAGIC,
        VERSION,
        KIND_REFERENCE_FRAME,
        flags,
        hand_dof,
        0,
        meta.session & 0xFFFFFFFF,
        meta.clock_id & 0xFFFFFFFF,
        meta.sequence,
        meta.t_capture_ns,
        _u32(meta.t_retargeted_ns - meta.t_capture_ns),
        _u32(meta.t_sent_ns - meta.t_retargeted_ns),
        float(frame.time),
    )
    body = header + payload.tobytes()
    return body + _tag(key, body) if key is not None else body


def decode(data: bytes, *, key: bytes | None = None, require_auth: bool = False) -> Packet:
    """Parse and validate one datagram; raises `WireError` for anything a robot must not obey."""
    n = len(data)
    if n < HEADER.size:
        raise WireError("size", f"{n} bytes, shorter than the {HEADER.size}-byte header")
    if n > MAX_PACKET_BYTES:
        raise WireError("size", f"{n} bytes, longer than the largest packet ({MAX_PACKET_BYTES})")
    (magic, version, kind, flags, hand_dof, reserved, session, clock_id, sequence, t_capture, d_retarget, d_send, ref_time) = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise WireError("magic", f"starts with {magic!r}, expected {MAGIC!r}")
    if version != VERSION:
        raise WireError("version", f"wire version {version}, this receiver speaks {VERSION}")
    if kind != KIND_REFERENCE_FRAME:
        raise WireError("kind", f"packet kind {kind}, expected {KIND_REFERENCE_FRAME} (reference frame)")
    if flags & ~KNOWN_FLAGS or reserved != 0 or hand_dof > MAX_HAND_DOF or bool(flags & FLAG_HAND) != (hand_dof > 0):
        raise WireError("flags", f"flags 0x{flags:04x}, hand_dof {hand_dof}, reserved {reserved}: not a valid combination")
    expected = packet_size(flags, hand_dof)
    if n != expected:
        raise WireError("size", f"{n} bytes, expected {expected} for flags 0x{flags:04x}")
    authenticated = False
    if flags & FLAG_MAC:
        if key is not None:
            if not hmac.compare_digest(_tag(key, memoryview(data)[: n - TAG_BYTES]), data[n - TAG_BYTES :]):
                raise WireError("bad_tag", "authentication tag does not match (wrong key or altered packet)")
            authenticated = True
    elif require_auth:
        raise WireError("unauthenticated", "packet carries no authentication tag and this receiver requires one")
    if require_auth and not authenticated:
        raise WireError("unauthenticated", "receiver requires authentication but has no key to check it")
    with np.errstate(invalid="ignore"):  # signalling NaNs from a garbage payload: refused just below, not warned about
        values = np.frombuffer(data, dtype="<f4", count=payload_floats(flags, hand_dof), offset=HEADER.size).astype(np.float64)
    if not np.all(np.isfinite(values)) or not np.isfinite(ref_time):
        raise WireError("nonfinite", "payload holds NaN or inf")
    return Packet(
        meta=PacketMeta(session, clock_id, sequence, t_capture, t_capture + d_retarget, t_capture + d_retarget + d_send),
        frame=_frame(values, flags, hand_dof, ref_time),
        has_velocities=bool(flags & FLAG_VELOCITIES),
        authenticated=authenticated,
        size=n,
    )


@dataclass(frozen=True)
class _Layout:
    """Where each field sits in a payload of given blocks, and the bounds every value must respect."""

    fields: dict[str, slice]
    lower: np.ndarray  # rejection bounds (limits widened by their tolerance)
    upper: np.ndarray
    clamp_lower: np.ndarray  # the real limits, applied to values inside the tolerance
    clamp_upper: np.ndarray


@lru_cache(maxsize=64)
def _layout(flags: int, hand_dof: int) -> _Layout:
    sizes = [("root_pos", 3), ("root_quat", 4), ("joint_pos", NUM_JOINTS)]
    if flags & FLAG_VELOCITIES:
        sizes += [("joint_vel", NUM_JOINTS), ("root_lin_vel", 3), ("root_ang_vel", 3)]
    if flags & FLAG_BODIES:
        sizes += [("body_pos", 3 * NUM_BODIES), ("body_quat", 4 * NUM_BODIES)]
    if flags & FLAG_HEAD:
        sizes.append(("head_pos", 2))
    if flags & FLAG_HAND:
        sizes.append(("hand_pos", hand_dof))
    fields, i = {}, 0
    for name, n in sizes:
        fields[name] = slice(i, i + n)
        i += n
    lo, hi = np.full(i, -np.inf), np.full(i, np.inf)
    limits = joint_limits()
    bound = {
        "root_pos": (-ROOT_POS_LIMIT_M, ROOT_POS_LIMIT_M),
        "joint_pos": (limits.lower - JOINT_RANGE_TOLERANCE_RAD, limits.upper + JOINT_RANGE_TOLERANCE_RAD),
        "joint_vel": (-JOINT_VEL_LIMIT, JOINT_VEL_LIMIT),
        "root_lin_vel": (-ROOT_LIN_VEL_LIMIT, ROOT_LIN_VEL_LIMIT),
        "root_ang_vel": (-ROOT_ANG_VEL_LIMIT, ROOT_ANG_VEL_LIMIT),
        "body_pos": (-ROOT_POS_LIMIT_M, ROOT_POS_LIMIT_M),
        "head_pos": (H.HEAD_LOWER - HEAD_RANGE_TOLERANCE_RAD, H.HEAD_UPPER + HEAD_RANGE_TOLERANCE_RAD),
        "hand_pos": (-HAND_LIMIT, HAND_LIMIT),
    }
    for name, (a, b) in bound.items():
        if name in fields:
            lo[fields[name]], hi[fields[name]] = a, b
    clo, chi = lo.copy(), hi.copy()
    clo[fields["joint_pos"]], chi[fields["joint_pos"]] = limits.lower, limits.upper
    if "head_pos" in fields:
        clo[fields["head_pos"]], chi[fields["head_pos"]] = H.HEAD_LOWER, H.HEAD_UPPER
    return _Layout(fields, lo, hi, clo, chi)


def _field_at(layout: _Layout, index: int) -> str:
    for name, sl in layout.fields.items():
        if sl.start <= index < sl.stop:
            return f"{name}[{index - sl.start}]"
    return f"value {index}"


def _frame(v: np.ndarray, flags: int, hand_dof: int, ref_time: float) -> ReferenceFrame:
    layout = _layout(flags, hand_dof)
    outside = (v < layout.lower) | (v > layout.upper)
    if outside.any():
        i = int(np.argmax(outside))
        raise WireError("range", f"{_field_at(layout, i)} = {v[i]:.4g}, outside [{layout.lower[i]:.4g}, {layout.upper[i]:.4g}]")
    np.clip(v, layout.clamp_lower, layout.clamp_upper, out=v)
    f = layout.fields
    root_quat = _unit_quaternions(v[f["root_quat"]].reshape(1, 4), "root_quat")[0]
    has_vel = "joint_vel" in f
    zeros = np.zeros
    return ReferenceFrame(
        time=float(ref_time),
        root_pos=v[f["root_pos"]],
        root_quat=root_quat,
        joint_pos=v[f["joint_pos"]],
        joint_vel=v[f["joint_vel"]] if has_vel else zeros(NUM_JOINTS),
        root_lin_vel=v[f["root_lin_vel"]] if has_vel else zeros(3),
        root_ang_vel=v[f["root_ang_vel"]] if has_vel else zeros(3),
        body_pos=v[f["body_pos"]].reshape(NUM_BODIES, 3) if "body_pos" in f else None,
        body_quat=_unit_quaternions(v[f["body_quat"]].reshape(NUM_BODIES, 4), "body_quat") if "body_quat" in f else None,
        head_pos=v[f["head_pos"]] if "head_pos" in f else None,
        hand_pos=v[f["hand_pos"]] if "hand_pos" in f else None,
    )


def _unit_quaternions(q: np.ndarray, name: str) -> np.ndarray:
    """(n, 4) quaternions renormalised; refused when a norm is off 1 by more than QUAT_NORM_TOLERANCE."""
    norm = np.sqrt(np.einsum("ij,ij->i", q, q))[:, None]
    err = np.abs(norm - 1.0)
    if (err > QUAT_NORM_TOLERANCE).any():
        i = int(np.argmax(err))
        raise WireError("range", f"{name}[{i}] has norm {float(norm[i, 0]):.3f}, expected 1 +- {QUAT_NORM_TOLERANCE}")
    return q / norm
