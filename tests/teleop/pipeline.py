"""A whole teleoperation link in one process over real loopback sockets: sender -> (fault relay) -> server on G1Sim."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

from omniclone.controller import JointReplayController
from omniclone.teleop.faults import FaultConfig, FaultRelay
from omniclone.teleop.phase import PhaseLockConfig
from omniclone.teleop.receiver import ReceiverConfig
from omniclone.runtime.sim_backend import SimBackend
from omniclone.teleop.sender import SendReport, Sender, stream
from omniclone.teleop.server import ServerConfig, TeleopServer
from omniclone.teleop.sources import MotionSource
from omniclone.runtime.supervisor import SupervisorConfig
from omniclone.teleop.wire import decode
from tests.helpers import swaying_clip

PERIOD_NS = 20_000_000
REALTIME = True  # SCHED_FIFO for the loop thread where permitted (falls back silently elsewhere)


class RecordingSender(Sender):
    """A Sender that remembers, per sequence number, the joint angles exactly as the wire carried them and the capture stamp."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.joints: dict[int, object] = {}
        self.captured_ns: dict[int, int] = {}

    def send(self, frame, t_capture_ns, t_retargeted_ns=None) -> bytes:
        sequence = self.sequence
        data = super().send(frame, t_capture_ns, t_retargeted_ns)
        self.joints[sequence] = decode(data).frame.joint_pos
        self.captured_ns[sequence] = t_capture_ns
        return data


@dataclass
class Pipeline:
    server: TeleopServer
    report: dict
    sent: SendReport
    sender: RecordingSender
    relay: FaultRelay | None
    first_capture_deadline_ns: int  # the sender's schedule: frame k is due to be captured k periods after this

    def capture_lateness_ns(self) -> dict[int, int]:
        """Per sequence number, how late the sender captured the frame against its own 50 Hz schedule."""
        first = min(self.sender.captured_ns)
        return {s: t - (self.first_capture_deadline_ns + (s - first) * PERIOD_NS) for s, t in self.sender.captured_ns.items()}


def _connected(backend: SimBackend) -> SimBackend:
    backend.connect()
    return backend


def run_pipeline(
    send_s: float,
    *,
    faults: FaultConfig | None = None,
    supervisor: SupervisorConfig = SupervisorConfig(ramp_s=0.0),
    buffer_frames: int = 2,
    phase_ms: float | None = None,
    tail_s: float = 0.4,
    phase_lock: bool = True,
    controller=None,
    limits=None,
) -> Pipeline:
    """Serve for the whole run, stream a looping clip for `send_s`; with `phase_ms`, the sender ticks that long after the server."""
    server = TeleopServer(
        ServerConfig(receiver=ReceiverConfig(listen=("127.0.0.1", 0)), supervisor=supervisor, buffer_frames=buffer_frames, keep_history=True, realtime=REALTIME,
                     phase_lock=PhaseLockConfig(enabled=phase_lock)),
        controller if controller is not None else JointReplayController(),
        _connected(SimBackend(camera="none")),
        limits=limits,
        summary_stream=None,
    )
    source = MotionSource(swaying_clip(seconds=3.0), 50.0, loop=True)  # before the loop starts: it is compute under the GIL
    address = server.open()
    relay = FaultRelay(address, faults).start() if faults is not None else None
    sender = RecordingSender(relay.address if relay else address)
    out: dict = {}
    thread = threading.Thread(target=lambda: out.update(report=server.run(duration_s=send_s + 0.6 + tail_s)), daemon=True)
    thread.start()
    while server.clock is None:
        time.sleep(0.005)
    start = server.clock.start_ns + 25 * PERIOD_NS + int((phase_ms or 0.0) * 1e6)
    sent = stream(source, sender, rate_hz=50.0, duration_s=send_s, first_deadline_ns=start)
    if relay is not None:
        relay.stop(flush=True)
    thread.join(timeout=send_s + 10)
    assert "report" in out, "the server loop did not finish"
    sender.close()
    return Pipeline(server, out["report"], sent, sender, relay, start)
