"""Stage 2: the retargeted clip streamed over UDP (loopback) through the teleop receiver into the `omniclone_g1`
sim robot, whose tracker follows it, while LeRobot's own record loop writes the episodes.

    sender thread: MotionSource (the clip, looped) -> Sender --UDP--> OmniCloneTeleop(source=udp)
    LeRobot record_loop: teleop.get_action() -> robot.send_action(); robot.get_observation() -> dataset
"""

from __future__ import annotations

import json
import shutil
import threading
import time
from pathlib import Path
from typing import Callable

import numpy as np

from omniclone.collect import OmniCloneG1, OmniCloneG1Config, OmniCloneTeleop, OmniCloneTeleopConfig, durable
from omniclone.teleop import udp_frame_source  # noqa: F401  (registers frame source "udp")
from omniclone.embodiment.timing import POLICY_HZ

REPO_ID = "omniclone/demo"
FIRST_FRAME_TIMEOUT_S = 5.0


class RecordingError(RuntimeError):
    pass


class TimedTeleop(OmniCloneTeleop):
    """`omniclone_teleop` on the UDP source that also keeps, for every frame it released, how long the frame spent
    on the wire (sent -> kernel arrival), in the receiver (arrival -> buffered) and in the FIFO (buffered -> released)."""

    def __init__(self, config: OmniCloneTeleopConfig) -> None:
        super().__init__(config)
        self.stage_ns: dict[str, list[int]] = {"network": [], "receive": [], "buffer": [], "capture_to_release": []}
        self._last_released = None

    def get_action(self):
        action = super().get_action()
        current = self.source.buffer.current
        if current is not None and current.stamps.released and current.stamps.released != self._last_released:
            s = current.stamps
            self._last_released = s.released
            self.stage_ns["network"].append(s.arrival - s.sent)
            self.stage_ns["receive"].append(s.buffered - s.arrival)
            self.stage_ns["buffer"].append(s.released - s.buffered)
            self.stage_ns["capture_to_release"].append(s.released - s.capture)
        return action

    def latency_ms(self) -> dict[str, dict]:
        out = {}
        for name, values in self.stage_ns.items():
            v = np.asarray(values, dtype=float) * 1e-6
            out[name] = {"n": int(v.size)} if v.size == 0 else {
                "n": int(v.size), "p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99)), "max": float(v.max())}
        return out


def _prepare_root(root: Path) -> None:
    """The dataset folder must be new; an earlier demo dataset there (and only that) is replaced."""
    if not root.exists():
        return
    info = root / "meta" / "info.json"
    if info.is_file() and json.loads(info.read_text()).get("robot_type") == "omniclone_g1":
        shutil.rmtree(root)
        return
    raise RecordingError(f"{root} exists and is not an omniclone_g1 dataset of an earlier demo: choose another --out")


def record_episodes(clip_path: Path, root: Path, *, episodes: int, seconds: float, task: str,
                    progress: Callable[[int, int], None] | None = None) -> dict:
    """Record `episodes` LeRobot episodes of `seconds` each at 50 Hz (head camera, state, command) into `root`."""
    from lerobot.configs.video import RGBEncoderConfig
    from lerobot.datasets import LeRobotDataset
    from lerobot.processor import make_default_processors
    from lerobot.scripts.lerobot_record import record_loop
    from lerobot.utils.feature_utils import hw_to_dataset_features

    from omniclone.collect.validate import validate_dataset
    from omniclone.motion import load_motion
    from omniclone.teleop.sender import Sender, stream
    from omniclone.teleop.sources import MotionSource

    root = Path(root)
    _prepare_root(root)
    clip = load_motion(clip_path, fps=POLICY_HZ)
    teleop = TimedTeleop(OmniCloneTeleopConfig(source="udp", listen="127.0.0.1:0", first_frame_timeout_s=0))
    # lock-step: simulated time advances one tick per row LeRobot records, so every row is a consecutive 50 Hz tick with
    # its own camera frame whatever the CPU load (a starved loop records fewer rows in the episode's wall time, none skipped)
    robot = OmniCloneG1(OmniCloneG1Config(camera="render", sim_clock="lockstep"))
    features = {**hw_to_dataset_features(robot.action_features, "action"),
                **hw_to_dataset_features(robot.observation_features, "observation")}
    stop = threading.Event()
    report: dict = {}
    sender = None
    send_thread = None
    dataset = None
    teleop.connect()
    try:
        port = teleop.source.receiver.address[1]
        sender = Sender(("127.0.0.1", port))
        source = MotionSource(clip, POLICY_HZ, loop=True)

        def send() -> None:
            report["send"] = stream(source, sender, rate_hz=POLICY_HZ, stop=stop)

        send_thread = threading.Thread(target=send, name="demo-teleop-sender", daemon=True)
        send_thread.start()
        if not teleop.wait_for_first_frame(FIRST_FRAME_TIMEOUT_S):
            raise RecordingError(f"no teleop frame arrived on 127.0.0.1:{port} within {FIRST_FRAME_TIMEOUT_S:g} s")
        durable.install()  # crash-safe episodes and the robot's episode resets, as lerobot-record gets them
        dataset = LeRobotDataset.create(REPO_ID, int(POLICY_HZ), features, root=root, robot_type=robot.name,
                                        streaming_encoding=True, encoder_threads=1,
                                        rgb_encoder=RGBEncoderConfig(vcodec="h264", preset="ultrafast"))
        robot.connect()
        processors = make_default_processors()
        events = {"exit_early": False, "stop_recording": False, "rerecord_episode": False}
        started = time.perf_counter()
        for episode in range(episodes):
            record_loop(robot=robot, events=events, fps=int(POLICY_HZ), teleop_action_processor=processors[0],
                        robot_action_processor=processors[1], robot_observation_processor=processors[2], dataset=dataset,
                        teleop=teleop, control_time_s=seconds, single_task=task)
            dataset.save_episode()
            if progress:
                progress(episode + 1, episodes)
        report["record_wall_s"] = time.perf_counter() - started
    finally:
        stop.set()
        if dataset is not None:
            dataset.finalize()
        if robot.is_connected:
            report["robot"] = robot.stats()
            robot.disconnect()
        if send_thread is not None:
            send_thread.join(timeout=2.0)
        if sender is not None:
            sender.close()
        receiver = teleop.source.receiver.counters.as_dict() if teleop.source is not None else {}
        teleop.disconnect()
    check = validate_dataset(root)
    if not check.ok:
        raise RecordingError(f"{root}: the recorded dataset does not validate: {'; '.join(check.errors[:5])}")
    info = json.loads((root / "meta" / "info.json").read_text())
    lengths = _episode_lengths(root)
    send = report.get("send")
    robot_stats = report.get("robot", {})
    return {
        "root": str(root),
        "episodes": check.episodes,
        "frames": check.frames,
        "episode_frames": lengths,
        "expected_frames_per_episode": int(round(seconds * POLICY_HZ)),
        "fps": check.fps,
        "features": {k: {"dtype": v["dtype"], "shape": list(v["shape"])} for k, v in info["features"].items()},
        "task": task,
        "teleop_latency_ms": teleop.latency_ms(),
        "receiver": receiver,
        "frames_sent": None if send is None else send.frames,
        "send_overruns": None if send is None else send.overruns,
        "robot": {k: robot_stats.get(k) for k in ("controller", "ticks", "deadline_misses", "tick_ms_p50", "tick_ms_p99", "tick_ms_max",
                                                  "observations", "observation_drops", "sim_clock", "camera_frames", "camera_dropped", "camera_mean_render_ms",
                                                  "commands_received", "safe_holds", "realtime_priority")},
        "record_wall_s": report.get("record_wall_s"),
        "loop_hz":  # rows per second of recording wall time (saving included)
            None if not report.get("record_wall_s") else check.frames / report["record_wall_s"],
    }


def _episode_lengths(root: Path) -> list[int]:
    import pyarrow.parquet as pq

    tables = [pq.read_table(p, columns=["episode_index", "length"]) for p in sorted((root / "meta" / "episodes").rglob("*.parquet"))]
    rows = sorted((int(e), int(n)) for t in tables for e, n in zip(t.column("episode_index").to_pylist(), t.column("length").to_pylist()))
    return [n for _, n in rows]
