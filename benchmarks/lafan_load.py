"""LAFAN1-G1 CSV of 7707 frames (walk1_subject1) to a MotionClip at 50 fps with all body states.

Goal (foundation issue): < 0.5 s. Uses ../shared/data/lafan1_g1; without it, a synthetic CSV of the
same size (stated in the output).
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from _report import shared_data, verdict, write_section  # noqa: E402
from omniclone import rotations as rot  # noqa: E402
from omniclone.embodiment import DEFAULT_JOINT_POS  # noqa: E402
from omniclone.embodiment.kinematics import g1_kinematics  # noqa: E402
from omniclone.motion import load_motion  # noqa: E402

GOAL_S = 0.5
FRAMES = 7707


def csv_path() -> tuple[Path, str]:
    data = shared_data()
    if data and (data / "lafan1_g1" / "walk1_subject1.csv").is_file():
        return data / "lafan1_g1" / "walk1_subject1.csv", "walk1_subject1.csv (Unitree LAFAN1-G1, 7707 frames at 30 fps)"
    t = np.arange(FRAMES) / 30.0
    rows = np.concatenate(
        [np.stack([0.8 * t, 0 * t, 0.78 + 0 * t], 1), rot.wxyz_to_xyzw(rot.yaw_to_quat(0.1 * t)), DEFAULT_JOINT_POS + 0.1 * np.sin(t)[:, None]], 1
    )
    path = Path(tempfile.mkdtemp()) / "synthetic.csv"
    np.savetxt(path, rows, delimiter=",", fmt="%.6f")
    return path, f"synthetic CSV of {FRAMES} frames (../shared/data absent)"


def load_once(path: Path) -> tuple[float, int]:
    t = time.perf_counter()
    clip = load_motion(path, fps=50)
    clip.body_states()
    clip.joint_vel, clip.root_lin_vel, clip.root_ang_vel  # noqa: B018 (derived on demand: force them)
    return time.perf_counter() - t, clip.num_frames


def main() -> None:
    path, label = csv_path()
    g1_kinematics()  # the Pinocchio model is built once per process, not per file
    times = []
    frames = 0
    for _ in range(7):
        dt, frames = load_once(path)
        times.append(dt)
    median = float(np.median(times))
    print(f"{label}: median {median:.3f} s, best {min(times):.3f} s -> {frames} frames at 50 fps with body states")
    body = "\n".join(
        [
            f"Input: {label}.",
            "",
            "| step | median of 7 runs |",
            "|---|---:|",
            f"| parse + validate + resample 30->50 fps + FK of 30 links + body/joint/root velocities | {median:.3f} s |",
            "",
            f"Output: {frames} frames. Goal < {GOAL_S} s: {verdict(median, GOAL_S, higher_is_better=False)}.",
        ]
    )
    write_section("lafan_load", "LAFAN1 CSV to MotionClip with body states (foundation)", body)


if __name__ == "__main__":
    main()
