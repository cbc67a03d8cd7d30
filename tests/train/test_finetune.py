"""PPO fine-tuning of a distilled student on the MuJoCo C back-end: advantages, the critic warm-up, runs, resumes and exports."""

import json

import numpy as np
import pytest

from omniclone.motion import load_motion

torch = pytest.importorskip("torch")
pytest.importorskip("mjlab")


@pytest.fixture(scope="module")
def walk_clip(walk_file):
    return load_motion(walk_file, fps=50.0)


@pytest.fixture(scope="module")
def distilled(shared_data, walk_clip, tmp_path_factory):
    """A tiny DAgger student of TWIST2 (the init of every fine-tuning run here)."""
    from omniclone.train.distill import DistillConfig, distill

    twist2 = shared_data / "baselines" / "twist2_1017_20k.onnx"
    if not twist2.is_file():
        pytest.skip(f"TWIST2 is not in {twist2.parent}")
    run = tmp_path_factory.mktemp("distill") / "run"
    cfg = DistillConfig(motion="walk", teacher=f"twist2:{twist2}?drift=3", run_dir=str(run), iterations=2, num_envs=4, steps_per_env=4,
                        batch_size=32, updates_per_iteration=1, save_interval=2, buffer_samples=1000, d_model=32, ffn_dim=64,
                        head_dims=(64,), beta_iterations=1)
    distill(cfg, [walk_clip], progress=False)
    return run


def test_gae_matches_a_hand_computed_trace():
    from omniclone.train.finetune import gae

    r = torch.tensor([[1.0], [0.0], [2.0]])
    v = torch.tensor([[0.5], [0.2], [1.0]])
    d = torch.tensor([[0.0], [1.0], [0.0]])  # the episode ends after step 1
    last = torch.tensor([3.0])
    g, lam = 0.9, 0.8
    d2 = 2.0 + g * 3.0 - 1.0
    d1 = 0.0 - 0.2  # nothing after the end
    d0 = 1.0 + g * 0.2 - 0.5
    expected = torch.tensor([[d0 + g * lam * d1], [d1], [d2]])
    adv, ret = gae(r, v, d, last, g, lam)
    torch.testing.assert_close(adv, expected)
    torch.testing.assert_close(ret, expected + v)


def test_finetune_warms_the_critic_first_then_moves_the_actor_resumes_and_exports(distilled, walk_clip, tmp_path):
    from omniclone.controller.export import read_metadata
    from omniclone.controller.tracker import TrackerController
    from omniclone.controller.twist2 import TWIST2_ACTUATION
    from omniclone.train.finetune import FinetuneConfig, finetune

    run = tmp_path / "ppo"
    cfg = FinetuneConfig(motion="walk", init=str(distilled), run_dir=str(run), iterations=1, num_envs=4, steps_per_env=6, epochs=2,
                         minibatches=2, critic_warmup=1, save_interval=1, critic_dims=(32,))
    finetune(cfg, [walk_clip], progress=False)
    init = torch.load(sorted(distilled.glob("model_*.pt"))[-1], weights_only=False)["model"]
    after_warmup = torch.load(run / "model_1.pt", weights_only=False)
    assert all(torch.equal(init[k], after_warmup["model"][k]) for k in init)  # the warm-up fits only the critic
    cfg.iterations = 3
    path = finetune(cfg, [walk_clip], resume=True, progress=False)
    moved = torch.load(run / "model_3.pt", weights_only=False)["model"]
    assert any(not torch.equal(init[k], moved[k]) for k in init if init[k].is_floating_point())
    records = [json.loads(line) for line in (run / "progress.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in records] == [1, 2, 3] and [r["warmup"] for r in records] == [True, False, False]
    assert records[-1]["samples"] == 3 * 4 * 6 and all(np.isfinite(r["reward_per_step"]) and r["value_loss"] >= 0 for r in records)
    assert records[0]["kl"] is None and records[-1]["kl"] is not None and records[-1]["terms"]["body_position"] > 0
    meta = read_metadata(path)
    assert meta["training"]["method"] == "dagger+ppo" and meta["training"]["iterations"] == 3 and meta["training"]["samples"] == 72
    assert meta["training"]["distillation"]["method"] == "dagger" and "twist2" in meta["training"]["teacher"]
    controller = TrackerController(path)
    assert controller.actuation.same_as(TWIST2_ACTUATION) and controller.layout.tokens[-1] == ("drift", 5)


def test_distillation_regulariser_pulls_the_actor_to_the_teacher_with_a_falling_weight(distilled, walk_clip, tmp_path):
    from omniclone.controller.export import read_metadata
    from omniclone.train.finetune import FinetuneConfig, distill_weight, finetune

    run = tmp_path / "ppo_reg"
    # one full-batch minibatch per update, so the first and last updates of an iteration see the same samples
    cfg = FinetuneConfig(motion="walk", init=str(distilled), run_dir=str(run), iterations=3, num_envs=4, steps_per_env=6, epochs=4,
                         minibatches=1, critic_warmup=1, save_interval=3, critic_dims=(32,), actor_lr=1e-3, desired_kl=10.0,
                         distill_coef=100.0, distill_iterations=4)
    assert [distill_weight(cfg, it) for it in (0, 1, 2, 3, 5, 9)] == [100.0, 100.0, 75.0, 50.0, 0.0, 0.0]
    path = finetune(cfg, [walk_clip], progress=False)
    records = [json.loads(line) for line in (run / "progress.jsonl").read_text().splitlines()]
    assert [r["distill_weight"] for r in records] == [100.0, 100.0, 75.0]
    assert records[0]["distill_loss_first"] is None  # the critic warm-up does not move the actor
    for r in records[1:]:  # the regulariser dominates the surrogate here: four Adam steps bring the actor towards the teacher
        assert 0 < r["distill_loss_last"] < 0.9 * r["distill_loss_first"], r
    reg = read_metadata(path)["training"]["distill_regulariser"]
    assert reg["coef"] == 100.0 and reg["iterations"] == 4 and "twist2" in reg["teacher"]
    assert distill_weight(FinetuneConfig(motion="m", init="i", run_dir="r"), 50) == 0.0  # off by default


def test_train_tracker_finetune_needs_a_distilled_init(walk_file, tmp_path, capsys):
    from omniclone.cli import main

    base = ["train-tracker", "--backend", "mujoco", "--stage", "finetune", "--recipe", str(walk_file), "--log-root", str(tmp_path / "runs")]
    assert main(base) == 2
    assert "--stage finetune needs --init RUN" in capsys.readouterr().err
    assert main([*base, "--init", str(tmp_path / "nothing")]) == 2
    assert "no such run directory or checkpoint" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()  # refused before any run directory was made
