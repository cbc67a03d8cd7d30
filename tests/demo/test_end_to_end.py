"""`omniclone demo` as a user runs it, on tiny settings: every stage for real, then the report's numbers checked
against the files the stages wrote."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from omniclone.cli import main
from omniclone.demo.vla import vla_available

pytestmark = pytest.mark.slow
SECONDS, ACT_STEPS, EVAL_SECONDS = 3, 5, 3  # the tracker video's seconds, ACT's training steps, the eval trial's limit


@pytest.fixture(scope="module")
def demo(cmu_bvh, tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("demo") / "out"
    argv = ["demo", "--out", str(out), "--bvh", str(cmu_bvh), "--episodes", "1",
            "--act-steps", str(ACT_STEPS), "--eval-trials", "1", "--eval-seconds", str(EVAL_SECONDS), "--rollout-seconds", str(SECONDS), "--bench-clips-per-stratum", "1"]
    if vla_available():
        argv += ["--skip", "vla"]  # only until the VLA bridge is merged; test_vla_stage_ran skips with the reason
    assert main(argv) == 0
    return {"out": out, "run": json.loads((out / "demo.json").read_text())}


def test_every_stage_ran_and_the_report_lists_their_times(demo):
    run = demo["run"]
    ran = {s for s, status in run["summary"]["status"].items() if status == "ran"}
    assert {"retarget", "record", "bench", "report"} <= ran
    md = (demo["out"] / "report.md").read_text()
    for stage in ran - {"report"}:
        assert re.search(rf"\| {stage} \| {run['summary']['timings_s'][stage]:.1f} s \|", md)


def test_dataset_holds_the_scripted_task_episode_with_its_verdict_and_the_report_says_so(demo):
    from lerobot.datasets import LeRobotDataset

    from omniclone.embodiment.task_layout import TASK_STRINGS, sample_layout
    from omniclone.tasks.grasp import home_wrists, right_hand_grasp
    from omniclone.tasks.plan import plan_task
    from omniclone.tasks.record import SETTLE_S

    rec = demo["run"]["stages"]["record"]
    ds = LeRobotDataset("omniclone/demo", root=demo["out"] / "dataset", video_backend="pyav")
    assert ds.num_episodes == 1 and ds.fps == 50 and rec["task"] == "pick_place"
    # lock-step: every tick of the layout's plan, the operator's waits at its gates and the settling time is a row
    layout = sample_layout("pick_place", 0)
    planned = int(round((plan_task(layout, right_hand_grasp(layout.object_edge), *home_wrists()).duration + SETTLE_S) * 50))
    planned += sum(rec["per_episode"][0]["operator_waited_frames"].values()) + rec["per_episode"][0]["operator_regrasp_frames"]
    # exactly, whatever the load: the episode starts on its stream's first frame and ends once its last row is taken
    assert ds.num_frames == planned == rec["frames"] == sum(rec["episode_frames"])
    assert {"observation.images.head", "observation.state", "action"} <= set(ds.features)
    assert tuple(ds[0]["observation.images.head"].shape) == (3, 480, 640)
    episode = ds.meta.episodes[0]
    assert list(episode["tasks"]) == [TASK_STRINGS["pick_place"]] == rec["task_strings"][0]
    assert episode["task_name"] == "pick_place" and episode["task_seed"] == 0
    assert bool(episode["task_success"]) == rec["per_episode"][0]["task_success"] == (rec["successes"] == 1)
    assert (episode["task_failure"] == "") == bool(episode["task_success"])
    assert rec["success_rate"] == rec["successes"] / 1
    assert rec["robot"]["falls"] == 0 and rec["robot"]["camera_frames"] >= 0.5 * ds.num_frames
    md = (demo["out"] / "report.md").read_text()
    assert f"**1 episodes, {ds.num_frames} frames at 50 fps**" in md
    verdict = "success" if episode["task_success"] else episode["task_failure"]
    assert f"| 0 | 0 | {ds.num_frames} | {verdict} |" in md


def test_bench_table_has_both_policies_and_hold_scores_zero(demo):
    bench = demo["run"]["stages"]["bench"]
    assert set(bench["overall"]) == {"default", "hold"}
    assert bench["overall"]["hold"]["sr"] == 0.0 and bench["overall"]["hold"]["episodes"] == 18
    md = (demo["out"] / "report.md").read_text()
    row = re.search(r"^\| hold \| 18 \| ([0-9.]+) \| (\d+) \|", md, re.M)
    assert row and float(row.group(1)) == 0.0 and int(row.group(2)) == bench["overall"]["hold"]["falls"]
    assert re.search(r"^\| default \| 18 \| ", md, re.M)


def test_report_files_exist_and_the_html_is_self_contained(demo):
    out = demo["out"]
    html = (out / "report.html").read_text()
    for name in ("robot.mp4", "robot.gif", "reference.mp4", "head_camera.png"):
        assert (out / "media" / name).stat().st_size > 10_000
    assert html.count("data:image/gif;base64,") == 1 and html.count("data:video/mp4;base64,") == 4  # tracker, reference, task x 2
    assert html.count("data:image/png;base64,") >= 3  # head camera and the two radar plots
    assert "src=\"media/" not in html and "src=\"/" not in html
    act = demo["run"]["stages"]["report"]["rollout"]["act_ms"]
    assert act["n"] == SECONDS * 50 and f"| {act['p50']:.2f} ms |" in (out / "report.md").read_text()


def test_vla_stage_trained_act_on_the_task_and_scored_it(demo):
    reason = vla_available()
    if reason:
        pytest.skip(f"stage 3 needs the VLA bridge: {reason}")
    vla = demo["run"]["stages"]["vla"]
    train, ev = vla["train"], vla["eval"]
    assert Path(train["recipe"]).name == "pick_place_act.yaml"
    assert train["type"] == "act" and train["chunk_size"] == 16 and len(train["losses"]) >= 2
    assert train["image_shape"] == [3, 96, 128] and train["dim_model"] == 256  # the recipe's images.size and width
    assert np.isfinite(train["last_loss"]) and train["last_loss"] < train["first_loss"]
    assert Path(train["policy"], "config.json").is_file()
    assert ev["task"] == "pick_place" and ev["trials"] == 1 and ev["seeds"] == [1000]  # task eval's own default seed
    assert ev["chunk"] == 16 and ev["exec"] == 8 and ev["max_seconds"] == EVAL_SECONDS
    trial = ev["per_trial"][0]
    assert ev["success_rate"] == ev["successes"] == int(trial["success"])
    assert trial["chunks_executed"] >= 1 and trial["inference_latency_ms_p50"] > 0  # the policy really ran
    assert 0.8 * EVAL_SECONDS < trial["seconds"] < 10 * EVAL_SECONDS
    if not trial["success"]:  # 5 steps of ACT: the cube stays where it was
        assert trial["unmet"] and sum(ev["failure_reasons"].values()) >= 1 and trial["failure"]
    md = (demo["out"] / "report.md").read_text()
    verdict = "success" if trial["success"] else trial["failure"]
    assert f"| 0 | 1000 | {verdict} |" in md


def test_report_has_the_task_sr_table_and_its_videos(demo):
    from omniclone.sim.video import read_video_frames

    run, out = demo["run"], demo["out"]
    rec, ev, media = run["stages"]["record"], run["stages"]["vla"]["eval"], run["stages"]["task_media"]
    md = (out / "report.md").read_text()
    assert "## The task: pick_place" in md and "| policy | trials | SR |" in md
    assert f"| scripted operator (the demonstrator; the recorded episodes) | 1 | {100 * rec['success_rate']:.1f} % |" in md
    assert f"| ACT, {ACT_STEPS} steps from scratch (`omniclone task eval`, unseen layouts) | 1 | {100 * ev['success_rate']:.1f} % |" in md
    for reason, n in ev["failure_reasons"].items():
        assert f"{n} of 1 trials {reason}" in md
    # the recorded episode's head camera, cut from the dataset's video file at half its 50 fps
    head = media["head_camera"]
    frames = read_video_frames(head["video"])
    assert len(frames) == head["frames"] == (rec["episode_frames"][0] + 1) // 2 and frames[0].shape == (480, 640, 3)
    # the view changes as the head and arm move (measured: a mean of 60 of 255 per channel between the first and middle frame)
    assert np.abs(frames[len(frames) // 2].astype(float) - frames[0].astype(float)).mean() > 10
    # the same layout in the third person, its whole plan straight on G1Sim
    third = media["third_person"]
    # its length is its own: the plan plus the gates' waits, which differ from the recorded episode's (measured: 894 and 974 ticks)
    assert third["seed"] == 0 and not third["fell"] and third["frames"] == (third["ticks"] + 1) // 2
    assert third["ticks"] >= third["plan_frames"] + sum(third["operator_waited_frames"].values()) + third["operator_regrasp_frames"]
    assert third["plan_frames"] > 0.6 * rec["episode_frames"][0]
    assert (third["failure"] == "") == third["success"]
    for name in ("task_head_camera.mp4", "task_episode.mp4"):
        assert (out / "media" / name).stat().st_size > 10_000 and f"](media/{name})" in md
