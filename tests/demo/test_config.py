"""The demo's settings and inputs: clear errors that name the option and what to pass."""

from __future__ import annotations

from pathlib import Path

import pytest

from omniclone.cli import main
from omniclone.demo import config as C
from omniclone.demo.config import DemoConfig, DemoInputError, default_bvh, resolve_bvh


@pytest.mark.parametrize("field,value,option", [
    ("episodes", 0, "--episodes"), ("act_steps", -3, "--act-steps"),
    ("eval_trials", 0, "--eval-trials"), ("eval_seconds", 0.0, "--eval-seconds"),
    ("bench_clips_per_stratum", 0, "--bench-clips-per-stratum"),
    ("rollout_seconds", -1.0, "--rollout-seconds"),
])
def test_bad_numbers_name_their_option(field, value, option):
    with pytest.raises(DemoInputError, match=option):
        DemoConfig(**{field: value})


def test_skip_names_the_stages_and_exec_must_fit_the_chunk():
    with pytest.raises(DemoInputError, match="unknown stage.*retarget, record, vla, bench, report"):
        DemoConfig(skip=frozenset({"train"}))
    with pytest.raises(DemoInputError, match="--serve-exec 20 is longer than --serve-chunk 16"):
        DemoConfig(serve_exec=20)
    assert not DemoConfig(skip=frozenset({"vla"})).runs("vla") and DemoConfig().runs("vla")


def test_missing_default_bvh_says_what_to_install_or_pass(tmp_path, monkeypatch):
    monkeypatch.setattr(C, "ASSIMP_BVH_DIR", tmp_path / "nowhere")
    monkeypatch.delenv(C.SHARED_DATA_ENV, raising=False)
    with pytest.raises(DemoInputError, match=r"assimp-testmodels.*Pass --bvh FILE"):
        default_bvh()
    (tmp_path / "shared" / "bvh").mkdir(parents=True)
    (tmp_path / "shared" / "bvh" / C.DEFAULT_BVH_NAME).write_text("HIERARCHY\n")
    monkeypatch.setenv(C.SHARED_DATA_ENV, str(tmp_path / "shared"))
    assert default_bvh() == tmp_path / "shared" / "bvh" / C.DEFAULT_BVH_NAME


def test_given_bvh_must_exist_and_be_a_bvh(tmp_path):
    with pytest.raises(DemoInputError, match="--bvh .*no such file"):
        resolve_bvh(tmp_path / "missing.bvh")
    other = tmp_path / "clip.npz"
    other.write_bytes(b"x")
    with pytest.raises(DemoInputError, match="expected a .bvh"):
        resolve_bvh(other)


def test_cli_help_and_errors(capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["demo", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for option in ("--out", "--bvh", "--episodes", "--act-steps", "--eval-trials", "--eval-seconds",
                   "--bench-clips-per-stratum", "--skip"):
        assert option in out
    for gone in ("--episode-seconds", "--act-image-size", "--serve-seconds"):  # the clip recorder's and vla-serve's
        assert gone not in out
    assert main(["demo", "--out", str(tmp_path), "--episodes", "0"]) == 2
    assert "--episodes must be positive" in capsys.readouterr().err
    assert main(["demo", "--out", str(tmp_path), "--eval-trials", "-1"]) == 2
    assert "--eval-trials must be positive, got -1" in capsys.readouterr().err
    assert main(["demo", "--out", str(tmp_path), "--skip", "retarget,warp"]) == 2
    assert "--skip warp" in capsys.readouterr().err
    assert main(["demo", "--out", str(tmp_path), "--bvh", str(tmp_path / "none.bvh")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert not (Path(tmp_path) / "demo.json").exists()  # nothing ran
