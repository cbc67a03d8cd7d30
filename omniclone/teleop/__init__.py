"""Teleoperation: wire protocol, sender, receiver, FIFO / zero-order-hold frame buffer, clocks and latency accounting."""

from omniclone.teleop.buffer import BufferTick, FrameBuffer, FrameStamps
from omniclone.teleop.receiver import Receiver, ReceiverConfig
from omniclone.teleop.sender import Sender, stream
from omniclone.teleop.server import ServerConfig, TeleopServer
from omniclone.teleop.supervisor import SupervisorConfig
from omniclone.teleop.wire import Packet, PacketMeta, WireError, decode, encode

__all__ = [
    "BufferTick",
    "FrameBuffer",
    "FrameStamps",
    "Packet",
    "PacketMeta",
    "Receiver",
    "ReceiverConfig",
    "Sender",
    "ServerConfig",
    "SupervisorConfig",
    "TeleopServer",
    "WireError",
    "decode",
    "encode",
    "stream",
]
