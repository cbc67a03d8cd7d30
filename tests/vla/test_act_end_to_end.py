"""Post-training and serving for real: ACT trained from scratch with `omniclone vla-train` on a dataset that
`lerobot-record` recorded from omniclone_g1 in sim, then served with `omniclone vla-serve` for 5 s of closed loop
in G1Sim (rendered head camera, the 47-value state, the task text)."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from omniclone.collect.layout import ACTION_NAMES, STATE_NAMES
from tests.collect.conftest import offline_env

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]
# ACT at 480x640 takes 0.6 s per chunk on a 2-core CPU alone and 1-2.5 s while the simulator renders and
# other work shares the machine: longer than a 16-step chunk lasts (0.32 s), so every such chunk would be
# stale. The test trains a 200-step chunk (4 s) and serves it with --chunk 200.
CHUNK = 200


def _vla_train(recorded, recipe: str, out: Path, steps: int, *sets: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "omniclone.cli", "vla-train", "--recipe", str(ROOT / "recipes" / "vla" / recipe),
           "--dataset", str(recorded["root"]), "--output", str(out), "--steps", str(steps), "--batch-size", "1", "--device", "cpu",
           "--set", "train.num_workers=0", "--set", "train.log_freq=1"]
    for item in sets:
        cmd += ["--set", item]
    return subprocess.Popen(cmd, env=offline_env(recorded["home"]), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)


@pytest.fixture(scope="module")
def trained(recorded, tmp_path_factory) -> dict:
    """ACT (2 steps) and diffusion (1 step, a small U-Net) trained at once: each trainer uses one torch thread."""
    stats_before = hashlib.sha256((recorded["root"] / "meta" / "stats.json").read_bytes()).hexdigest()
    act_out, diffusion_out = tmp_path_factory.mktemp("vla_act"), tmp_path_factory.mktemp("vla_diffusion")
    runs = {
        "act": _vla_train(recorded, "act.yaml", act_out, 2, "train.save_freq=2", f"policy.chunk_size={CHUNK}"),
        "diffusion": _vla_train(recorded, "diffusion.yaml", diffusion_out, 1, "train.save_freq=1",
                                "policy.down_dims=[32,64,128]"),
    }
    logs = {name: run.communicate(timeout=900)[0] for name, run in runs.items()}
    for name, run in runs.items():
        assert run.returncode == 0, f"{name}:\n{logs[name][-4000:]}"
    return {"out": act_out, "log": logs["act"], "stats_before": stats_before,
            "model": act_out / "train" / "checkpoints" / "last" / "pretrained_model",
            "diffusion_model": diffusion_out / "train" / "checkpoints" / "last" / "pretrained_model"}


def test_vla_train_runs_lerobot_train_on_a_floored_view_and_names_the_checkpoint(trained, recorded):
    log = trained["log"]
    losses = [float(line.split("loss:")[1].split()[0]) for line in log.splitlines() if " step:" in line and "loss:" in line]
    assert len(losses) == 2 and all(np.isfinite(losses)), log[-2000:]
    assert "omniclone vla-serve --policy" in log
    names = json.loads((trained["model"] / "omniclone_features.json").read_text())
    assert names == {"observation.state": list(STATE_NAMES), "action": list(ACTION_NAMES)}
    config = json.loads((trained["model"] / "config.json").read_text())
    assert config["type"] == "act" and config["chunk_size"] == CHUNK and config["pretrained_backbone_weights"] is None
    view_stats = json.loads((trained["out"] / "dataset" / "meta" / "stats.json").read_text())
    raw_stats = json.loads((recorded["root"] / "meta" / "stats.json").read_text())
    for key in ("observation.state", "action"):
        assert min(view_stats[key]["std"]) >= 0.01  # the hands never move in these demos: std 0 in the data
        assert min(raw_stats[key]["std"]) < 0.01
        np.testing.assert_allclose(view_stats[key]["mean"], raw_stats[key]["mean"])
    # the dataset itself is untouched; the view links its videos and data
    assert hashlib.sha256((recorded["root"] / "meta" / "stats.json").read_bytes()).hexdigest() == trained["stats_before"]
    assert (trained["out"] / "dataset" / "videos").is_symlink() and (trained["out"] / "dataset" / "data").is_symlink()


SERVE_S = 8  # an inference takes 1-3 s here (more while the other test worker is busy): enough for two chunks


def test_vla_serve_runs_the_trained_act_for_eight_seconds_in_g1sim(trained, recorded, tmp_path, monkeypatch, capsys):
    from omniclone.cli import main

    for key, value in offline_env(recorded["home"]).items():
        if key.startswith(("HF_", "TRANSFORMERS")):
            monkeypatch.setenv(key, value)
    log = tmp_path / "serve.jsonl"
    code = main(["vla-serve", "--policy", str(trained["model"]), "--chunk", str(CHUNK), "--exec", "8", "--duration", str(SERVE_S),
                 "--task", "stand and turn in place", "--log", str(log), "--quiet"])
    captured = capsys.readouterr()
    assert code == 0, captured.err[-3000:]
    report = json.loads((tmp_path / "serve.summary.json").read_text())
    assert report["policy"].startswith("LeRobot act from") and "inference process" in report["policy"]  # the default
    child = int(report["policy"].rsplit("inference process ", 1)[1].rstrip(")"))
    with pytest.raises(ProcessLookupError):  # the policy process ended (and was reaped) with the session
        os.kill(child, 0)
    assert report["action_columns"] == 47
    assert SERVE_S * 50 - 10 <= report["ticks"] + report["skipped_deadlines"] <= SERVE_S * 50 + 2
    assert report["chunks_received"] >= 2 and report["chunks_executed"] >= 1, report
    assert report["inference_errors"] == report["chunks_invalid"] == report["controller_errors"] == 0
    assert report["executed_steps"] > 0 and report["inference_latency_ms_p50"] > 100  # a real network on a CPU
    # inference takes a second or more here, in its own process, and never holds up the 50 Hz loop
    assert report["deadline_misses"] + report["skipped_deadlines"] <= 0.02 * report["ticks"], report
    records = [json.loads(line) for line in log.read_text().splitlines()]
    started = [r for r in records if r["type"] == "chunk_started"]
    assert started and all(r["first_step"] == r["start_tick"] - r["obs_tick"] > 0 for r in started)
    tracking = [r for r in records if r["type"] == "tick" and r["mode"] == "tracking"]
    assert tracking and all(0 < r["step"] < CHUNK for r in tracking)  # holding starts where a chunk ends


def test_diffusion_recipe_trains_here_and_predicts_from_two_observation_steps(trained, recorded):
    """The diffusion recipe through lerobot-train (one step), then its checkpoint as vla-serve loads it."""
    from omniclone.vla.lerobot_policy import LeRobotChunkPolicy
    from omniclone.vla.policy import PolicyObservation

    policy = LeRobotChunkPolicy(trained["diffusion_model"], "cpu", threads=1)
    assert policy.observation_offsets == (-1, 0) and policy.chunk_size == 16 and policy.action_names == ACTION_NAMES
    rng = np.random.default_rng(3)
    state = np.asarray(json.loads((recorded["root"] / "meta" / "stats.json").read_text())["observation.state"]["mean"])
    obs = PolicyObservation(5, 0.1, [state, state], [rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)] * 2, "stand")
    chunk = policy.predict_chunk(obs)
    assert chunk.shape == (16, 47) and np.isfinite(chunk).all()
