"""Recording `omniclone_g1` datasets with LeRobot's own `lerobot-record`, offline (the session's shared recording,
fixture `recorded`, lives in tests/conftest.py: the collect and vla tests use the same one)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


BIN = Path(sys.executable).parent
EPISODES, SECONDS, FPS = 2, 2, 50
REPO_ID = "omniclone/ci_sim"


def offline_env(home: Path) -> dict[str, str]:
    """Nothing may reach the network: the Hub and datasets offline, LeRobot's folders under `home`."""
    env = dict(os.environ)
    env.update(HF_HUB_OFFLINE="1", HF_DATASETS_OFFLINE="1", TRANSFORMERS_OFFLINE="1", WANDB_MODE="disabled",
               HF_HOME=str(home / "hf"), HF_LEROBOT_HOME=str(home / "lerobot"), OMP_NUM_THREADS="1")
    return env


def lerobot_record(root: Path, home: Path, *, episodes: int, seconds: float, camera: str = "render",
                   stats: Path | None = None, background: bool = False, extra: tuple[str, ...] = ()):
    cmd = [
        str(BIN / "lerobot-record"), "--robot.type=omniclone_g1", "--teleop.type=omniclone_teleop",
        f"--robot.camera={camera}", f"--dataset.repo_id={REPO_ID}", f"--dataset.root={root}", f"--dataset.fps={FPS}",
        f"--dataset.num_episodes={episodes}", f"--dataset.episode_time_s={seconds}", "--dataset.reset_time_s=0",
        "--dataset.single_task=stand and turn in place", "--dataset.push_to_hub=false", "--dataset.streaming_encoding=true",
        "--dataset.rgb_encoder.vcodec=h264", "--dataset.rgb_encoder.preset=ultrafast", "--dataset.encoder_threads=2",
        "--play_sounds=false",
    ]
    if stats is not None:
        cmd.append(f"--robot.stats_path={stats}")
    cmd += list(extra)  # later settings win
    if background:
        return subprocess.Popen(cmd, env=offline_env(home), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    return subprocess.run(cmd, env=offline_env(home), capture_output=True, text=True, timeout=300)


def record_and_kill(root: Path, home: Path, *, saved: int = 2, timeout_s: float = 300) -> int:
    """lerobot-record 6 episodes of 2 s (synthetic camera), SIGKILL it 0.7 s into the episode after `saved` were
    saved; returns how many episodes meta/info.json then holds."""
    import json
    import signal
    import time

    proc = lerobot_record(root, home, episodes=6, seconds=2, camera="synthetic", background=True)
    try:
        deadline = time.monotonic() + timeout_s
        done = 0
        while time.monotonic() < deadline and proc.poll() is None:
            info = root / "meta" / "info.json"
            try:
                done = json.loads(info.read_text())["total_episodes"]
            except (FileNotFoundError, json.JSONDecodeError):  # not there yet, or LeRobot is rewriting it in place
                pass
            if done >= saved:
                break
            time.sleep(0.05)
        assert done >= saved, f"lerobot-record did not save {saved} episodes: {proc.stderr.read()[-2000:] if proc.poll() is not None else ''}"
        time.sleep(0.7)  # well inside the next 2 s episode
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    return json.loads((root / "meta" / "info.json").read_text())["total_episodes"]
