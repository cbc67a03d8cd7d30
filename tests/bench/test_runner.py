"""The runner end to end on a tiny suite: oracle scores 0 mm / 100 %, hold fails, results resume, reports exist."""

import json

import pytest

from omniclone.bench.builder import build_suite, import_clips
from omniclone.bench.errors import PolicySpecError
from omniclone.bench.policies import parse_policy, unique_names
from omniclone.bench.report import write_reports
from omniclone.bench.runner import run_benchmark
from omniclone.bench.strata import Stratum
from omniclone.bench.suite import load_manifest, read_clip

TINY = [Stratum.parse("walk/slow"), Stratum.parse("squat/high")]


@pytest.fixture(scope="module")
def tiny_suite(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite")
    build_suite(out, seed=3, strata=TINY, clips_per_stratum=2, workers=2)
    return out


def test_suite_is_deterministic_and_round_trips(tiny_suite, tmp_path):
    again = tmp_path / "again"
    build_suite(again, seed=3, strata=TINY[:1], clips_per_stratum=2, workers=1)
    a, b = load_manifest(tiny_suite), load_manifest(again)
    for ea, eb in zip(a.clips[:2], b.clips):
        assert ea.id == eb.id and ea.seed == eb.seed and ea.statistics == eb.statistics
        assert (read_clip(tiny_suite, ea).joint_pos == read_clip(again, eb).joint_pos).all()
    assert a.format == "omnibench-suite" and a.version == 1 and a.seed == 3
    assert a.statistics["walk/slow"]["clips"] == 2 and a.statistics["walk/slow"]["paper"] == 1.03


def test_generated_clips_import_into_their_own_strata(tiny_suite, tmp_path):
    manifest = load_manifest(tiny_suite)
    paths = [tiny_suite / e.path for e in manifest.clips]
    imported, rows = import_clips(paths, tmp_path / "imported")
    assert [(e.category, e.level) for e in imported.clips] == [(e.category, e.level) for e in manifest.clips]
    assert all(r.windows == 1 for r in rows)


def test_oracle_is_exact_hold_fails_and_runs_resume(tiny_suite, tmp_path):
    specs = unique_names([parse_policy("oracle"), parse_policy("hold")])
    calls = []
    results = run_benchmark(tiny_suite, specs, tmp_path, workers=2, progress=lambda d, t, r: calls.append(r))
    oracle, hold = results["oracle"], results["hold"]
    assert len(oracle) == len(hold) == 4
    assert all(r.success and r.mpjpe_global_mm < 1e-6 and r.mpjpe_root_mm < 1e-6 for r in oracle)  # mm: MuJoCo vs our FK
    assert all(r.velocity_error < 0.05 for r in oracle)  # analytic vs finite-difference body velocities
    assert sum(r.success for r in hold) < 4
    assert sum(r is not None for r in calls) == 8
    calls.clear()
    again = run_benchmark(tiny_suite, specs, tmp_path, workers=2, progress=lambda d, t, r: calls.append(r))
    assert calls == [None]  # nothing left to run
    assert [r.mpjpe_global_mm for r in again["hold"]] == [r.mpjpe_global_mm for r in hold]
    paths = write_reports(again, tmp_path)
    table = paths["markdown"].read_text()
    oracle_row = next(line for line in table.splitlines() if line.startswith("| oracle |") and "**100**" in line)
    assert "| **100** | **0** |" in oracle_row  # best SR and best MPJPE of the column, in bold
    data = json.loads(paths["json"].read_text())
    assert data["policies"]["oracle"]["strata"]["overall"]["sr"] == 1.0
    assert paths["radar_mpjpe"].stat().st_size > 10_000 and paths["radar_sr"].stat().st_size > 10_000
    assert "walk/slow" in paths["csv"].read_text()


def test_policy_specs():
    assert parse_policy("oracle").name == "oracle"
    with pytest.raises(PolicySpecError, match="unknown policy spec"):
        parse_policy("bogus")
    with pytest.raises(PolicySpecError, match="needs a file"):
        parse_policy("twist2")
    with pytest.raises(PolicySpecError, match="no such file"):
        parse_policy("twist2:/nonexistent.onnx")
    with pytest.raises(PolicySpecError, match="takes no file"):
        parse_policy("hold:/x")


def test_the_shipped_tracker_runs_through_both_specs(tiny_suite, tmp_path):
    from omniclone.controller.tracker import default_tracker_path

    specs = unique_names([parse_policy("default"), parse_policy(f"tracker:{default_tracker_path()}")])
    assert specs[1].kind == "tracker" and specs[1].name == "tracker-student"
    ids = [c.id for c in load_manifest(tiny_suite).clips[:2]]
    results = run_benchmark(tiny_suite, specs, tmp_path, workers=2, clips=ids)
    a, b = results["default"], results["tracker-student"]
    assert len(a) == len(b) == 2
    for ra, rb in zip(a, b):  # the same policy under two names: the same episodes
        assert ra.frames_tracked == rb.frames_tracked > 0 and ra.mpjpe_global_mm == pytest.approx(rb.mpjpe_global_mm)
        assert ra.mpjpe_global_mm > 0


def test_tracker_spec_needs_an_exported_policy(tmp_path):
    ckpt = tmp_path / "model_9.pt"
    ckpt.write_bytes(b"not really")
    spec = parse_policy(str(ckpt))
    assert spec.kind == "tracker" and spec.name == "tracker-model_9"
    with pytest.raises(PolicySpecError, match="exports .pt checkpoints first"):
        spec.build()


def test_a_changed_clip_or_policy_file_runs_again(tiny_suite, tmp_path):
    import shutil

    from omniclone.controller.tracker import default_tracker_path
    from omniclone.motion import save_motion

    suite = tmp_path / "suite"
    shutil.copytree(tiny_suite, suite)
    policy = tmp_path / "mine.onnx"
    shutil.copy(default_tracker_path(), policy)
    specs = [parse_policy("hold"), parse_policy(f"tracker:{policy}")]
    entry = load_manifest(suite).clips[0]
    calls = []

    def run():
        calls.clear()
        run_benchmark(suite, specs, tmp_path / "res", workers=1, clips=[entry.id], progress=lambda d, t, r: calls.append(r))
        return sum(r is not None for r in calls)

    assert run() == 2
    assert run() == 0  # unchanged: nothing runs
    save_motion(read_clip(suite, entry).transformed(translation=(0.0, 0.0, 0.02)), suite / entry.path)
    assert run() == 2  # the clip changed: both policies track it again
    policy.write_bytes(policy.read_bytes()[:-1] + b"\0")  # a different policy file under the same name
    assert run() == 1  # only the tracker's episode is stale
