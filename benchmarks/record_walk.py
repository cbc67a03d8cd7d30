"""A 60 s `lerobot-record` of a retargeted walk on `omniclone_g1` (sim, the default tracker): does the robot stay up?

Goal (tracker issue): a 60 s recording of a retargeted walk records a robot that never falls. The walk is
LAFAN1-G1 `walk2_subject3.csv` (Unitree's retargeting of LAFAN1; subject 3 was left out of the tracker's
training), played by `omniclone_teleop`, recorded as a user would: one 60 s episode, the rendered head camera, h264.
The robot follows the clip itself (`collect.motion_reference`: root translation and look-ahead, on the robot's
clock). Two clocks, both measured in the same run: lock-step (`--robot.sim_clock=lockstep`: sim and clip advance
one 50 Hz tick per recorded row, whatever the load: how sim datasets are generated; LeRobot's episode is given
LOCKSTEP_WALL_S of wall time, and the goal needs at least 60 s of simulated time in it) and the wall clock (robot
and clip in real time, as with a live operator; a starved CPU slews the sim, and the clip with it). A fall is the pelvis below `FALL_HEIGHT_M`, counted by the sim
back-end itself in its stats. Also: the rows recorded, and how closely the robot's joints follow the
commanded ones in the dataset (mean |commanded - measured| over the 29 joints).
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from _report import shared_data, verdict, write_section  # noqa: E402

SECONDS = 60
CLIP = "walk2_subject3.csv"
FPS = 50
CAMERA = os.environ.get("RECORD_WALK_CAMERA", "render")  # synthetic: no rendering load beside the control loop


LOCKSTEP_WALL_S = float(os.environ.get("RECORD_WALK_LOCKSTEP_WALL_S", 3 * SECONDS))  # a loaded machine records < 50 rows/s
CLOCKS = tuple(os.environ.get("RECORD_WALK_CLOCKS", "lockstep,wall").split(","))  # both, in one run, by default


def record(motion: Path, home: Path, clock: str) -> tuple[Path, dict, float]:
    """lerobot-record one SECONDS-long episode offline on `clock`; returns the dataset root, the robot's stats and the wall time."""
    root, stats = home / "dataset", home / "record_stats.json"
    clock_args = ["--robot.sim_clock=lockstep"] if clock == "lockstep" else ["--robot.sim_clock=wall"]
    env = dict(os.environ, HF_HUB_OFFLINE="1", HF_DATASETS_OFFLINE="1", WANDB_MODE="disabled",
               HF_HOME=str(home / "hf"), HF_LEROBOT_HOME=str(home / "lerobot"), OMP_NUM_THREADS="1")
    cmd = [
        str(Path(sys.executable).parent / "lerobot-record"), "--robot.type=omniclone_g1", "--teleop.type=omniclone_teleop",
        f"--teleop.motion={motion}", f"--robot.camera={CAMERA}", f"--robot.stats_path={stats}",
        "--dataset.repo_id=omniclone/walk60", f"--dataset.root={root}", f"--dataset.fps={FPS}", "--dataset.num_episodes=1",
        f"--dataset.episode_time_s={LOCKSTEP_WALL_S if clock == 'lockstep' else SECONDS:g}", "--dataset.reset_time_s=0", "--dataset.single_task=walk",
        "--dataset.push_to_hub=false", "--dataset.streaming_encoding=true", "--dataset.rgb_encoder.vcodec=h264",
        "--dataset.rgb_encoder.preset=ultrafast", "--play_sounds=false", *clock_args,
    ]
    start = time.perf_counter()
    result = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=LOCKSTEP_WALL_S + SECONDS + 600)
    wall = time.perf_counter() - start
    if result.returncode != 0:
        raise SystemExit(f"lerobot-record failed (exit {result.returncode}):\n{result.stderr[-3000:]}")
    return root, json.loads(stats.read_text()), wall


def joint_following(root: Path) -> tuple[int, float]:
    """(rows, mean |action joints - state joints| in rad) of the recorded episode."""
    import pyarrow.parquet as pq

    from omniclone.embodiment.g1 import NUM_JOINTS

    tables = [pq.read_table(p) for p in sorted((root / "data").rglob("*.parquet"))]
    state = np.concatenate([np.stack(t.column("observation.state").to_numpy(zero_copy_only=False)) for t in tables])
    action = np.concatenate([np.stack(t.column("action").to_numpy(zero_copy_only=False)) for t in tables])
    return len(state), float(np.abs(action[:, :NUM_JOINTS] - state[:, :NUM_JOINTS]).mean())


def main() -> None:
    from omniclone.runtime.sim_backend import FALL_HEIGHT_M

    data = shared_data()
    motion = data / "lafan1_g1" / CLIP if data is not None else None
    if motion is None or not motion.is_file():
        print(f"skipped: {CLIP} needs ../shared/data/lafan1_g1 (set OMNICLONE_SHARED_DATA)")
        return
    rows_md = []
    for clock in CLOCKS:
        with tempfile.TemporaryDirectory() as tmp:
            root, stats, wall = record(motion, Path(tmp), clock)
            rows, joint_err = joint_following(root)
        falls = stats["falls"]
        print(json.dumps({k: v for k, v in stats.items() if not isinstance(v, list)}))
        sim_s = rows / FPS
        print(f"{clock}: {CLIP}: {rows} rows ({sim_s:.1f} s of robot time) in {wall:.0f} s wall; falls {falls} at {stats['fall_times_s']}; "
              f"pelvis min {stats['pelvis_height_min_m']} m; mean joint |command - measured| {joint_err:.3f} rad")
        met = falls == 0 and (clock != "lockstep" or sim_s >= SECONDS)
        rows_md.append(
            f"| `{CLIP}` | {clock} | {wall:.0f} s wall | {rows} ({sim_s:.1f} s) | {falls}"
            f"{' (at ' + ', '.join(f'{t:.1f} s' for t in stats['fall_times_s']) + ')' if falls else ''} | "
            f"{stats['pelvis_height_min_m']:.3f} m | {joint_err:.3f} rad | {verdict(int(met), 1)} |")
    body = "\n".join([
        "| walk (LAFAN1-G1, held-out subject 3) | clock | recorded | rows at 50 Hz (robot time) | falls (pelvis < "
        f"{FALL_HEIGHT_M} m) | lowest pelvis | mean joint abs(command - measured) | goal: no fall (lockstep: in >= {SECONDS} s) |",
        "|---|---|---|---|---|---|---|---|",
        *rows_md,
    ]) + (
        "\n\n`lerobot-record --robot.type=omniclone_g1 --teleop.type=omniclone_teleop --teleop.motion=...` with the "
        "default tracker and the rendered head camera; the fall count and lowest pelvis height are the sim back-end's "
        "own stats (`--robot.stats_path`). The robot follows the clip itself (root translation, look-ahead, its own clock). "
        f"lockstep: `--robot.sim_clock=lockstep` (every row one tick of sim and clip; a {LOCKSTEP_WALL_S:g} s wall-clock "
        "episode). wall: robot and clip in real time; fewer rows than 50 per second mean LeRobot's loop was starved by "
        "the machine's other work, and the sim (with the clip) then slews behind the wall clock."
    )
    write_section("record_walk", "A 60 s recording of a retargeted walk (default tracker)", body)


if __name__ == "__main__":
    main()
