"""train-tracker end to end on the CPU: a teacher smoke run, student distillation from it, resume, CLI errors."""

import json

import pytest

pytest.importorskip("mjlab")

from omniclone.cli import main  # noqa: E402
from omniclone.controller.export import read_metadata  # noqa: E402
from omniclone.train.launch import TrainTrackerOptions, latest_checkpoint, train_tracker  # noqa: E402
from omniclone.train.task import STUDENT_TASK, TEACHER_TASK  # noqa: E402


@pytest.fixture(scope="module")
def teacher_run(walk_file, tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    assert main(["train-tracker", "--backend", "mjlab", "--recipe", str(walk_file), "--stage", "teacher", "--num-envs", "16", "--iterations", "2",
                 "--save-interval", "1", "--log-root", str(root)]) == 0
    (run,) = list((root / "walk_forward_teacher").iterdir())
    return run


def test_teacher_smoke_run_writes_checkpoints_onnx_and_logs(teacher_run):
    assert latest_checkpoint(teacher_run).name == "model_1.pt"
    meta = read_metadata(teacher_run / "teacher.onnx")
    assert meta["kind"] == "teacher" and meta["architecture"] == "transformer" and meta["observation_size"] == 1311
    records = [json.loads(line) for line in (teacher_run / "progress.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in records] == [0, 1]
    last = records[-1]
    assert set(last["reward_terms"]) >= {"torso_position", "body_position", "ee_position", "action_rate", "contact_air_time", "joint_acceleration"}
    assert last["mpjpe_mm"] > 0 and last["steps_per_s"] > 0 and "surrogate" in last["losses"]
    assert any(p.name.startswith("events.out.tfevents") for p in teacher_run.iterdir())


def test_student_distillation_from_the_teacher(teacher_run, walk_file, tmp_path):
    run = train_tracker(TrainTrackerOptions(str(walk_file), stage="student", teacher=str(teacher_run / "model_1.pt"), num_envs=16, iterations=2, log_root=str(tmp_path)))
    meta = read_metadata(run / "student.onnx")
    assert meta["kind"] == "student" and meta["observation_size"] == 738
    records = [json.loads(line) for line in (run / "progress.jsonl").read_text().splitlines()]
    assert len(records) == 2 and records[-1]["losses"]["behavior"] > 0

    from omniclone.controller.tracker import TrackerController
    from omniclone.motion import load_motion
    from omniclone.sim import G1Sim, G1SimConfig

    clip = load_motion(walk_file)
    controller = TrackerController(run / "student.onnx")
    state = G1Sim(G1SimConfig(with_head=False)).reset(clip.frame(0))
    window = [clip.frame(i) for i in range(controller.horizon + 1)]
    controller.reset(state, window)
    assert controller.act(state, window).joint_targets.shape == (29,)


def test_resume_continues_from_the_last_checkpoint(teacher_run, walk_file, tmp_path):
    run = train_tracker(TrainTrackerOptions(str(walk_file), num_envs=16, iterations=1, resume=str(teacher_run)))
    records = [json.loads(line) for line in (run / "progress.jsonl").read_text().splitlines()]
    assert records[0]["iteration"] == 1  # picked up after model_1.pt
    assert run.parent == teacher_run.parent


def test_cli_refuses_a_student_without_teacher_and_missing_files(walk_file, tmp_path, capsys):
    assert main(["train-tracker", "--backend", "mjlab", "--recipe", str(walk_file), "--stage", "student"]) == 2
    assert "--teacher" in capsys.readouterr().err
    assert main(["train-tracker", "--backend", "mjlab", "--recipe", str(tmp_path / "nope.yaml")]) == 2
    assert main(["train-tracker", "--backend", "mjlab", "--recipe", str(walk_file), "--stage", "student", "--teacher", str(tmp_path / "x.pt")]) == 2


def test_tasks_are_registered_with_mjlab():
    import mjlab  # noqa: F401  (the entry point registers them)
    from mjlab.tasks.registry import list_tasks, load_runner_cls

    assert TEACHER_TASK in list_tasks() and STUDENT_TASK in list_tasks()
    assert load_runner_cls(STUDENT_TASK).__name__ == "StudentRunner"


def test_checkpoint_export_reproduces_the_runs_onnx(teacher_run, tmp_path):
    import numpy as np

    from omniclone.controller.onnx_policy import OnnxPolicy
    from omniclone.train.evaluate import export_checkpoint_onnx

    path = export_checkpoint_onnx(teacher_run / "model_1.pt", tmp_path / "t.onnx")
    x = np.random.default_rng(0).normal(size=(3, 1311)).astype(np.float32)
    np.testing.assert_allclose(OnnxPolicy(path)(x), OnnxPolicy(teacher_run / "teacher.onnx")(x), atol=1e-6)
    assert read_metadata(path)["iteration"] == 1


def test_g1sim_evaluation_of_the_hold_baseline_on_a_standing_clip():
    from omniclone.controller.base import HoldController
    from omniclone.bench.episode import track_clip
    from tests.train.conftest import standing_clip

    result = track_clip(HoldController(), standing_clip(), seconds=4.0)
    assert not result.success and 25 < result.frames_tracked < 150  # PD to the default pose falls over within seconds
    assert result.mpjpe_global_mm > result.mpjpe_root_mm > 10.0
