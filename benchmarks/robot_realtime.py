"""The simulated omniclone_g1 in real time: its 50 Hz control thread, the head camera rendered at 30 Hz,
and — while LeRobot's own record loop writes a crash-safe dataset (h264 ultrafast, streaming) —
control-loop deadline misses.

Runs, all with the robot's rendered head camera and the default teleoperator clip:
1. `alone`: the robot with nobody reading it, 20 s;
2. `robot`: LeRobot's record loop without a dataset for 20 s (what lerobot-teleoperate does);
3. `recording`: the same loop writing episodes, 60 s in all (3 episodes of 20 s);
4. `recording, thread`: the same with the camera rendered in a thread of the robot's process
   (`camera_process=False`, the earlier design), the baseline for the render worker process;
5. `recording, pick_place`: the same recording in the `pick_place` task scene (table, cube, physical
   fingers on both hands, elliptic contacts; a new layout per episode).

Goals (issue 7): the simulated robot with its 30 Hz camera keeps real time; 0 deadline misses at
50 Hz in a 60 s recording. Other helpers share this 2-core machine: the load average is reported.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from _report import verdict, write_section  # noqa: E402

EVENTS = {"exit_early": False, "stop_recording": False, "rerecord_episode": False}


def session(seconds: float, episodes: int, root: Path | None, caller: bool = True, camera_process: bool = True, scene: str = "empty") -> dict:
    from lerobot.configs.video import RGBEncoderConfig
    from lerobot.datasets import LeRobotDataset
    from lerobot.processor import make_default_processors
    from lerobot.scripts.lerobot_record import record_loop
    from lerobot.utils.feature_utils import hw_to_dataset_features

    from omniclone.collect import OmniCloneG1, OmniCloneG1Config, OmniCloneTeleop, OmniCloneTeleopConfig, durable

    durable.install()  # what lerobot-record's plugin import installs

    robot = OmniCloneG1(OmniCloneG1Config(min_free_disk_mb=100, camera_process=camera_process, scene=scene))
    teleop = OmniCloneTeleop(OmniCloneTeleopConfig())
    dataset = None
    if root is not None:
        features = {**hw_to_dataset_features(robot.action_features, "action"), **hw_to_dataset_features(robot.observation_features, "observation")}
        dataset = LeRobotDataset.create("bench/realtime", 50, features, root=root, robot_type=robot.name, streaming_encoding=True,
                                        rgb_encoder=RGBEncoderConfig(vcodec="h264", preset="ultrafast"), encoder_threads=2)
    processors = make_default_processors()
    teleop.connect()
    robot.connect()
    load0 = os.getloadavg()[0]
    wall0, sim0 = time.perf_counter(), robot.backend.sim.time
    frames0 = robot.backend.frames
    for _ in range(episodes if caller else 0):
        record_loop(robot=robot, events=dict(EVENTS), fps=50, teleop_action_processor=processors[0], robot_action_processor=processors[1],
                    robot_observation_processor=processors[2], dataset=dataset, teleop=teleop, control_time_s=seconds / episodes,
                    single_task="benchmark")
        if dataset is not None:
            dataset.save_episode()
    if not caller:  # the robot on its own: control thread and camera, nobody reading
        time.sleep(seconds)
    wall, sim = time.perf_counter() - wall0, robot.backend.sim.time - sim0
    frames = robot.backend.frames - frames0
    load1 = os.getloadavg()[0]
    if dataset is not None:
        dataset.finalize()
    stats = robot.stats()
    robot.disconnect()
    teleop.disconnect()
    stats.update(wall_run_s=wall, sim_run_s=sim, camera_fps_sim_time=frames / sim, realtime_factor=sim / wall,
                 frames_recorded=dataset.num_frames if dataset is not None else None, load=(load0, load1))
    return stats


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        alone = session(20.0, 1, None, caller=False)
        robot = session(20.0, 1, None)
        rec = session(60.0, 3, Path(tmp) / "ds")
        rec_thread = session(60.0, 3, Path(tmp) / "ds_thread", camera_process=False)
        rec_scene = session(60.0, 3, Path(tmp) / "ds_scene", scene="pick_place")
    for name, s in (("alone", alone), ("robot", robot), ("recording", rec), ("recording, thread", rec_thread), ("recording, pick_place", rec_scene)):
        print(name, json.dumps({k: s[k] for k in ("realtime_factor", "camera_fps_sim_time", "camera_mean_render_ms", "camera_dropped",
                                                  "ticks", "deadline_misses", "tick_ms_p99", "wake_late_ms_p99", "observation_drops", "load")}))
    body = "\n".join([
        "Sim back-end, head camera rendered (MuJoCo, OSMesa, one llvmpipe thread) at 30 Hz of simulation time in a worker "
        "process of its own (the default; last row: in a thread of the robot's process, the earlier design), default "
        "teleoperator clip, controller " + f"`{robot['controller']}`, LeRobot 0.6.1's `record_loop` at 50 Hz driving it in-process.",
        "",
        "| run | wall s | sim s / wall s | camera frames per sim s | render ms (mean) | captures dropped | ticks | deadline misses | tick p99 ms | wake-up late p99 ms | observations dropped | load avg (1 min) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
        *[
            f"| {name} | {s['wall_run_s']:.1f} | {s['realtime_factor']:.3f} | {s['camera_fps_sim_time']:.1f} | {s['camera_mean_render_ms']:.1f} | "
            f"{s['camera_dropped']} | {s['ticks']} | {s['deadline_misses']} | {s['tick_ms_p99']:.2f} | {s['wake_late_ms_p99']:.2f} | "
            f"{s['observation_drops']} | {s['load'][0]:.1f} -> {s['load'][1]:.1f} |"
            for name, s in (("robot + camera on its own, no caller (20 s)", alone), ("driven by LeRobot's loop, no dataset (20 s)", robot),
                            ("recording 3 x 20 s, h264 ultrafast streaming, 2 threads", rec),
                            ("same recording, camera rendered in a thread (baseline)", rec_thread),
                            ("same recording in the pick_place scene (table, cube, fingered hands)", rec_scene))
        ],
        "",
        f"The robot keeps real time on its own (sim s / wall s >= 0.99 with >= 29.5 camera frames per sim second): "
        f"{verdict(min(alone['realtime_factor'] / 0.99, alone['camera_fps_sim_time'] / 29.5), 1.0)}. "
        "Driven by LeRobot's loop it runs at the pace of that loop (below, when the loaded machine slows the loop down). "
        f"Deadline misses in the 60 s recording: {rec['deadline_misses']}; goal 0: {verdict(-rec['deadline_misses'], 0)}. "
        f"Frames recorded: {rec['frames_recorded']} of 3000 ticks' worth. "
        f"Baseline in the same run, camera rendered in a thread: {rec_thread['deadline_misses']} misses, tick p99 {rec_thread['tick_ms_p99']:.2f} ms. "
        f"In the pick_place scene (the task issue's goal: 0 misses in 60 s with the scene, both hands and the 30 Hz camera): "
        f"{rec_scene['deadline_misses']} misses, tick p99 {rec_scene['tick_ms_p99']:.2f} ms, {rec_scene['camera_fps_sim_time']:.1f} camera frames "
        f"per sim s: {verdict(-rec_scene['deadline_misses'], 0)}. The teleoperator there is the same clip, not a task: this run measures time, not the task.",
        "A deadline miss is a tick that finished after the next one was due (20 ms). When the caller falls behind, the "
        "sim back-end stretches its ticks (up to 4x) instead of dropping observations, so a real-time factor below 1 "
        "means the machine could not keep up, not lost data. The load average counts other helpers' jobs on the same 2 cores.",
    ])
    write_section("robot_realtime", "Simulated omniclone_g1: real time with its 30 Hz camera, deadline misses while recording", body)


if __name__ == "__main__":
    main()
