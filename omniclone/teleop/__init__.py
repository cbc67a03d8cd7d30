"""Teleoperation: wire protocol, sender, receiver, latency accounting and `teleop serve` (the FIFO / zero-order-hold
frame buffer and the reference supervisor it feeds live in `omniclone.runtime`)."""

from omniclone.teleop.receiver import Receiver, ReceiverConfig
from omniclone.teleop.sender import Sender, stream
from omniclone.teleop.server import ServerConfig, TeleopServer
from omniclone.teleop.wire import Packet, PacketMeta, WireError, decode, encode

__all__ = [
    "Packet",
    "PacketMeta",
    "Receiver",
    "ReceiverConfig",
    "Sender",
    "ServerConfig",
    "TeleopServer",
    "WireError",
    "decode",
    "encode",
    "stream",
]
