"""Runs the demo's stages in order with one progress display (a numbered line per stage with its elapsed time,
a tqdm bar inside long stages), keeps each stage's result in OUT/stages/<stage>.json (so `--skip` can reuse an
earlier run's), and ends with the report and a summary."""

from __future__ import annotations

import json
import os
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Callable

from omniclone.demo.config import STAGES, TASK, DemoConfig, DemoInputError, resolve_bvh

TITLES = {
    "retarget": "retarget a human mocap clip to the G1",
    "record": f"record scripted {TASK} episodes through UDP teleop into the omniclone_g1 sim robot (head camera rendered)",
    "vla": f"post-train ACT on the episodes and measure its {TASK} SR in closed loop (omniclone task eval)",
    "bench": "mini OmniBench: the default tracker and the hold baseline",
    "report": "render the robot and the task, and write the report",
}


class StageError(RuntimeError):
    """A stage that failed or cannot run; the message says which and why."""


def _bar(desc: str):
    from tqdm import tqdm

    bar = tqdm(total=0, desc=f"      {desc}", unit="", leave=False, file=sys.stderr, dynamic_ncols=True)

    def update(done: int, total: int) -> None:
        if bar.total != total:
            bar.total = total
            bar.refresh()
        bar.update(done - bar.n)

    return bar, update


@contextmanager
def _progress(desc: str):
    bar, update = _bar(desc)
    try:
        yield update
    finally:
        bar.close()


class Demo:
    def __init__(self, config: DemoConfig, say: Callable[[str], None] = print) -> None:
        self.config = config
        self.say = say
        self.out = Path(config.out)
        self.results: dict[str, dict] = {}
        self.timings: dict[str, float] = {}
        self.status: dict[str, str] = {}

    # -- bookkeeping ----------------------------------------------------------------------------

    def _path(self, stage: str) -> Path:
        return self.out / "stages" / f"{stage}.json"

    def _load(self, stage: str) -> dict | None:
        path = self._path(stage)
        return json.loads(path.read_text()) if path.is_file() else None

    def _save(self, stage: str, result: dict) -> None:
        path = self._path(stage)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result, indent=1, default=str))

    def _need(self, stage: str, by: str) -> dict:
        result = self.results.get(stage)
        if result is None:
            raise StageError(f"stage {by} needs the result of stage {stage}, which was skipped and has no earlier result in "
                             f"{self._path(stage)}; run without --skip {stage} once")
        return result

    # -- the run ----------------------------------------------------------------------------------

    def run(self) -> dict:
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        import torch

        torch.set_num_threads(1)
        cfg = self.config
        bvh = resolve_bvh(cfg.bvh) if cfg.runs("retarget") else None
        self.out.mkdir(parents=True, exist_ok=True)
        started = time.perf_counter()
        for k, stage in enumerate(STAGES, 1):
            head = f"[{k}/{len(STAGES)}] {stage}: {TITLES[stage]}"
            if not cfg.runs(stage):
                earlier = self._load(stage)
                if earlier is not None:
                    self.results[stage] = earlier
                self.status[stage] = "skipped (earlier result reused)" if earlier is not None else "skipped"
                self.say(f"{head} ... {self.status[stage]}")
                continue
            self.say(f"{head} ...")
            _quiet_encoders()
            t = time.perf_counter()
            try:
                result = getattr(self, f"_{stage}")(bvh) if stage == "retarget" else getattr(self, f"_{stage}")()
            except StageError:
                raise
            except Exception as exc:  # noqa: BLE001 - reported with the stage's name; the earlier stages' files stay
                raise StageError(f"stage {stage} failed: {type(exc).__name__}: {exc}") from exc
            self.timings[stage] = time.perf_counter() - t
            self.results[stage] = result
            self.status[stage] = "ran"
            if stage != "report":
                self._save(stage, result)
            self.say(f"      done in {self.timings[stage]:.1f} s (total {time.perf_counter() - started:.0f} s): {self._line(stage, result)}")
        summary = {"timings_s": self.timings, "total_s": time.perf_counter() - started, "status": self.status,
                   "report": self.results.get("report", {}).get("markdown")}
        (self.out / "demo.json").write_text(json.dumps({"summary": summary, "stages": self.results}, indent=1, default=str))
        return summary

    # -- stages -------------------------------------------------------------------------------------

    def _retarget(self, bvh: Path) -> dict:
        from omniclone.demo.stages import retarget_stage

        with _progress("retarget") as progress:
            return retarget_stage(bvh, self.out / "retarget", progress=progress)

    def _record(self) -> dict:
        from omniclone.demo.record import record_task_episodes

        with _progress("episodes") as progress:
            return record_task_episodes(self.out / "dataset", episodes=self.config.episodes, progress=progress)

    def _vla(self) -> dict:
        from omniclone.demo.vla import evaluate_on_task, train_act, vla_available

        reason = vla_available()
        if reason:
            raise StageError(f"stage vla cannot run: {reason}; pass --skip vla to run the other stages")
        cfg = self.config
        dataset = Path(self._need("record", "vla")["root"])
        with _progress("ACT steps") as progress:
            trained = train_act(dataset, self.out / "vla" / "act", steps=cfg.act_steps, batch_size=cfg.act_batch_size,
                                progress=progress)
        self.say(f"      trained {trained['steps']} steps in {trained['wall_s']:.0f} s (loss {trained['first_loss']:.3g} -> "
                 f"{trained['last_loss']:.3g}); evaluating {cfg.eval_trials} {TASK} trials of up to {cfg.eval_seconds:g} s "
                 f"with chunk {cfg.serve_chunk}, exec {cfg.serve_exec}")
        with _progress("eval trials") as progress:
            evaluated = evaluate_on_task(Path(trained["policy"]), self.out / "vla" / "eval", trials=cfg.eval_trials,
                                         max_seconds=cfg.eval_seconds, chunk=cfg.serve_chunk, exec_steps=cfg.serve_exec,
                                         progress=progress)
        return {"train": trained, "eval": evaluated}

    def _bench(self) -> dict:
        from omniclone.demo.stages import bench_stage

        bars: dict[str, tuple] = {}

        def progress(phase: str, done: int, total: int) -> None:
            if phase not in bars:
                for bar, _ in bars.values():
                    bar.close()
                bars[phase] = _bar(phase)
            bars[phase][1](done, total)

        try:
            return bench_stage(self.out / "bench", self.config.bench_clips_per_stratum, workers=self.config.workers, progress=progress)
        finally:
            for bar, _ in bars.values():
                bar.close()

    def _report(self) -> dict:
        from omniclone.demo.report import write_report
        from omniclone.demo.stages import tracker_rollout

        retargeted = self._need("retarget", "report")
        with _progress("render") as progress:
            rollout = tracker_rollout(Path(retargeted["clip"]), self.out / "media", seconds=self.config.rollout_seconds or float("inf"), progress=progress)
        self.results["rollout"] = rollout
        self._save("rollout", rollout)
        recorded = self.results.get("record")
        if recorded:
            self.results["task_media"] = self._task_media(recorded)
            self._save("task_media", self.results["task_media"])
        timings = dict(self.timings)
        paths = write_report(self.out, self.results, timings, self.config)
        return {"rollout": rollout, **{k: str(v) for k, v in paths.items()}}

    def _task_media(self, recorded: dict) -> dict:
        """The report's task videos: the recorded episode 0's head camera, and its layout filmed in the third person."""
        from omniclone.demo.record import episode_video
        from omniclone.demo.stages import task_episode_render

        media = self.out / "media"
        head = episode_video(Path(recorded["root"]), 0, media / "task_head_camera.mp4")
        third = task_episode_render(recorded["task"], int(recorded["per_episode"][0]["task_seed"]), media)
        return {"head_camera": head, "third_person": third}

    @staticmethod
    def _line(stage: str, r: dict) -> str:
        if stage == "retarget":
            return f"{r['frames']} frames at {r['fps']:g} Hz ({r['duration_s']:.1f} s) from {Path(r['bvh']).name}"
        if stage == "record":
            return (f"{r['episodes']} {r['task']} episodes, {r['frames']} frames at {r['fps']:g} fps in {r['root']}; scripted operator "
                    f"SR {100 * r['success_rate']:.0f} % ({r['successes']} of {r['episodes']})")
        if stage == "vla":
            e = r["eval"]
            reasons = ", ".join(f"{n} x {reason}" for reason, n in e["failure_reasons"].items())
            return (f"ACT SR {100 * e['success_rate']:.0f} % ({e['successes']} of {e['trials']} trials)"
                    + (f"; failures: {reasons}" if reasons else ""))
        if stage == "bench":
            return "; ".join(f"{p}: SR {100 * o['sr']:.0f} %, {o['falls']} falls of {o['episodes']}" for p, o in r["overall"].items())
        return f"{r.get('markdown')}"


def _quiet_encoders() -> None:
    """FFmpeg's encoder chatter (x264's statistics) and LeRobot's torchcodec fallback warning off.

    LeRobot's video encoder hands FFmpeg's logging back to FFmpeg's own callback after each
    episode (`av.logging.restore_default_callback`), which prints at INFO; in the demo's process
    that hand-back re-installs PyAV's callback at ERROR instead.
    """
    import logging

    import av.logging

    logging.getLogger("lerobot.utils.import_utils").setLevel(logging.ERROR)
    av.logging.set_level(av.logging.ERROR)
    if not getattr(av.logging.restore_default_callback, "_omniclone_quiet", False):
        def restore_quietly() -> None:
            av.logging.set_level(av.logging.ERROR)

        restore_quietly._omniclone_quiet = True
        av.logging.restore_default_callback = restore_quietly


def run_demo(config: DemoConfig, say: Callable[[str], None] = print) -> dict:
    """Run the demo; raises DemoInputError for bad settings and StageError for a stage that fails."""
    return Demo(config, say).run()
