"""The demo's stages that need no LeRobot session: retargeting, the mini OmniBench, and the tracker rollout and
task episode that the report's renders come from. Each returns a plain JSON-able dict of what it did and measured."""

from __future__ import annotations

import shutil
import time
from pathlib import Path
from typing import Callable

import numpy as np

Progress = Callable[[int, int], None]


def retarget_stage(bvh: Path, out_dir: Path, progress: Progress | None = None) -> dict:
    """The human BVH retargeted offline onto the G1 (calibrated on its first frame) and saved as a 50 Hz clip."""
    from omniclone.embodiment.timing import POLICY_HZ
    from omniclone.motion import save_motion
    from omniclone.retarget import OFFLINE_CONFIG, load_human_motion, motion_quality, retarget

    start = time.perf_counter()
    human = load_human_motion(bvh)
    result = retarget(human, fps=POLICY_HZ, calibrate_on=0, config=OFFLINE_CONFIG, progress=progress)
    clip = result.clip
    out_dir.mkdir(parents=True, exist_ok=True)
    path = save_motion(clip, out_dir / f"{Path(bvh).stem}.g1.npz")
    quality = motion_quality(clip)
    errors = result.end_effector_error()
    return {
        "bvh": str(bvh),
        "skeleton": human.skeleton.name,
        "human_frames": int(human.num_frames),
        "human_fps": float(human.fps),
        "operator_height_m": float(human.standing_height(0)),
        "clip": str(path),
        "frames": int(clip.num_frames),
        "fps": float(clip.fps),
        "duration_s": float(clip.duration),
        "lowest_foot_point_cm": 100 * float(quality.lowest_foot_point),
        "stance_foot_speed_mps": float(quality.stance_foot_speed),
        "joints_outside_limits": int(quality.joints_outside_limits),
        "end_effector_error_mm": {link: 1000 * float(e["mean"]) for link, e in errors.items()},
        "frames_per_s": clip.num_frames / (time.perf_counter() - start),
    }


def bench_stage(out_dir: Path, clips_per_stratum: int, *, workers: int = 2, policies: tuple[str, ...] = ("default", "hold"),
                progress: Callable[[str, int, int], None] | None = None) -> dict:
    """A mini OmniBench: `clips_per_stratum` procedural clips of each of the 18 strata, every policy on every clip;
    the table and radar plots written by the bench package's own reports."""
    from omniclone.bench.builder import build_suite
    from omniclone.bench.policies import parse_policy, unique_names
    from omniclone.bench.report import OVERALL, score_table, write_reports
    from omniclone.bench.runner import run_benchmark

    if out_dir.exists():
        shutil.rmtree(out_dir)  # never resume episodes of an earlier, differently sized run
    suite, results_dir = out_dir / "suite", out_dir / "results"
    start = time.perf_counter()
    manifest = build_suite(suite, 0, workers=workers, clips_per_stratum=clips_per_stratum,
                           progress=None if progress is None else (lambda d, n: progress("build suite", d, n)))
    built_s = time.perf_counter() - start
    specs = unique_names([parse_policy(p) for p in policies])
    results = run_benchmark(suite, specs, results_dir, workers=workers,
                            progress=None if progress is None else (lambda d, n, r: progress("run", d, n)))
    paths = write_reports(results, results_dir, {s.name: s.spec for s in specs}, title="Mini OmniBench")
    table = score_table(results)
    overall = {policy: row[OVERALL].as_dict() for policy, row in table.items()}
    return {
        "clips": len(manifest.clips),
        "clips_per_stratum": clips_per_stratum,
        "policies": {s.name: s.spec for s in specs},
        "overall": overall,
        "strata": {policy: {k: s.as_dict() for k, s in row.items() if k != OVERALL} for policy, row in table.items()},
        "build_s": built_s,
        "run_s": time.perf_counter() - start - built_s,
        "files": {k: str(p) for k, p in paths.items()},
    }


def tracker_rollout(clip_path: Path, out_dir: Path, *, seconds: float, video_fps: float = 25.0, gif_width: int = 320,
                    progress: Progress | None = None) -> dict:
    """The default tracker follows the retargeted clip in G1Sim from its first frame: mp4 and gif from the chase
    camera, the reference posed kinematically beside it, and the time of every `act` call."""
    from omniclone.bench.metrics import EpisodeScorer, frame_errors
    from omniclone.controller.tracker import default_tracker
    from omniclone.embodiment import head as H
    from omniclone.embodiment.timing import POLICY_HZ
    from omniclone.motion import load_motion
    from omniclone.sim import G1Sim, G1SimConfig
    from omniclone.sim.video import VideoWriter

    clip = load_motion(clip_path, fps=POLICY_HZ)
    clip = clip.time_slice(0.0, min(seconds, clip.duration))
    frames = [clip.frame(i) for i in range(clip.num_frames)]
    n = len(frames)
    every = max(1, int(round(POLICY_HZ / video_fps)))
    out_dir.mkdir(parents=True, exist_ok=True)
    controller = default_tracker()
    sim, reference = G1Sim(G1SimConfig(actuation=controller.actuation)), G1Sim()
    horizon = int(getattr(controller, "horizon", 0))
    window = lambda k: [frames[min(k + i, n - 1)] for i in range(horizon + 1)]  # noqa: E731
    act_ms: list[float] = []
    gif_frames = []
    scorer = EpisodeScorer()
    fell_at = None
    try:
        state = sim.reset(frames[0])
        controller.reset(state, window(0))
        with VideoWriter(out_dir / "robot.mp4", POLICY_HZ / every) as video, VideoWriter(out_dir / "reference.mp4", POLICY_HZ / every) as ref_video:
            for k in range(n - 1):
                t = time.perf_counter()
                action = controller.act(state, window(k))
                act_ms.append(1e3 * (time.perf_counter() - t))
                sim.step(action.joint_targets, action.head_targets)
                state = sim.state()
                target = frames[k + 1]
                errors = frame_errors(state.body_pos, state.body_lin_vel, state.root_pos, state.root_quat,
                                      target.body_pos, target.body_lin_vel, target.root_pos, target.root_quat)
                if scorer.failed_at is None and not scorer.add(k + 1, errors) and scorer.fell:
                    fell_at = (k + 1) / POLICY_HZ
                if k % every == 0:
                    image = sim.render(H.TRACKING_CAMERA_NAME, 480, 640)
                    video.write(image)
                    reference.set_kinematic(target.root_pos, target.root_quat, target.joint_pos)
                    ref_video.write(reference.render(H.TRACKING_CAMERA_NAME, 480, 640))
                    if k % (2 * every) == 0:
                        gif_frames.append(image)
                if progress:
                    progress(k + 1, n - 1)
            head = sim.render(H.HEAD_CAMERA_NAME)
            video_frames = video.frames
    finally:
        sim.close()
        reference.close()
    _write_gif(out_dir / "robot.gif", gif_frames, fps=POLICY_HZ / (2 * every), width=gif_width)
    _write_png(out_dir / "head_camera.png", head)
    score = scorer.result("default", clip.name or "clip", "-", n)
    return {
        "clip": str(clip_path),
        "seconds": (n - 1) / POLICY_HZ,
        "video": str(out_dir / "robot.mp4"),
        "reference_video": str(out_dir / "reference.mp4"),
        "gif": str(out_dir / "robot.gif"),
        "head_camera": str(out_dir / "head_camera.png"),
        "video_frames": video_frames,
        "video_fps": POLICY_HZ / every,
        "tracked_s": score.frames_tracked / POLICY_HZ,
        "success": bool(score.success),
        "fell_at_s": fell_at,
        "mpjpe_global_mm": float(score.mpjpe_global_mm),
        "act_ms": _percentiles(act_ms),
    }


class _FilmedSim:
    """A G1Sim that films itself with the chase camera after every `every`-th step; anything else is the sim's own."""

    def __init__(self, sim, video, every: int) -> None:
        self._sim, self._video, self._every, self._steps = sim, video, every, 0

    def __getattr__(self, name: str):
        return getattr(self._sim, name)

    def step(self, *args) -> None:
        from omniclone.embodiment import head as H

        self._sim.step(*args)
        if self._steps % self._every == 0:
            self._video.write(self._sim.render(H.TRACKING_CAMERA_NAME, 480, 640))
        self._steps += 1


def task_episode_render(task: str, seed: int, out_dir: Path, *, video_fps: float = 25.0) -> dict:
    """The scripted operator's episode of layout `seed` straight on G1Sim (`tasks.episode`: no network, no recorder),
    filmed in the third person; its own verdict, which may differ from the recorded episode's (docs/tasks.md)."""
    from omniclone.controller.spec import make_controller
    from omniclone.embodiment.actuation import actuation_of
    from omniclone.embodiment.task_layout import sample_layout
    from omniclone.embodiment.timing import POLICY_HZ
    from omniclone.sim import G1Sim, G1SimConfig
    from omniclone.sim.video import VideoWriter
    from omniclone.tasks.episode import run_scripted_episode

    every = max(1, int(round(POLICY_HZ / video_fps)))
    _, controller = make_controller("default")
    layout = sample_layout(task, seed)
    path = Path(out_dir) / "task_episode.mp4"
    start = time.perf_counter()
    with G1Sim(G1SimConfig(scene=task, actuation=actuation_of(controller))) as sim, VideoWriter(path, POLICY_HZ / every) as video:
        figures = run_scripted_episode(layout, controller, _FilmedSim(sim, video, every))
        frames = video.frames
    return {
        "video": str(path),
        "task": task,
        "seed": seed,
        "frames": frames,
        "video_fps": POLICY_HZ / every,
        "ticks": figures.ticks,
        "plan_frames": figures.plan_frames,
        "operator_waited_frames": figures.waited,
        "operator_regrasp_frames": figures.regrasp_frames,
        "success": bool(figures.outcome.success),
        "failure": figures.outcome.failure,
        "cube_lift_m": figures.cube_lift,
        "fell": figures.fell,
        "wall_s": time.perf_counter() - start,
    }


def _percentiles(values_ms: list[float]) -> dict:
    v = np.asarray(values_ms, dtype=float)
    if v.size == 0:
        return {"n": 0}
    return {"n": int(v.size), "mean": float(v.mean()), "p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99)),
            "max": float(v.max())}


def _write_png(path: Path, image: np.ndarray) -> None:
    from PIL import Image

    Image.fromarray(image).save(path)


def _write_gif(path: Path, frames: list[np.ndarray], *, fps: float, width: int) -> None:
    from PIL import Image

    if not frames:
        raise ValueError(f"{path}: no frames to write")
    h, w = frames[0].shape[:2]
    size = (width, int(round(h * width / w)))
    images = [Image.fromarray(f).resize(size, Image.BILINEAR).quantize(colors=128, method=Image.Quantize.MEDIANCUT) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(round(1000 / fps)), loop=0, optimize=True)
