"""Recipes, the training view (normalisation floors, feature groups), hub-weight recipes offline, and a
subset-trained checkpoint mapped back onto the robot's command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from omniclone.collect.layout import ACTION_NAMES, GROUPS, STATE_DIM, STATE_NAMES
from omniclone.vla.action_space import ActionSpace, command_plan_vector, group_names
from omniclone.vla.lerobot_policy import LeRobotChunkPolicy
from omniclone.vla.policy import PolicyObservation
from omniclone.vla.train import (
    RecipeError,
    build_training_view,
    columns_of,
    floored_stats,
    lerobot_train_command,
    load_recipe,
    view_modality,
)
from omniclone.vla.untrained import untrained_act_checkpoint

ROOT = Path(__file__).resolve().parents[2]
RECIPES = sorted((ROOT / "recipes" / "vla").glob("*.yaml"))
UPPER_BODY = ["waist", "left_arm", "right_arm", "left_hand", "right_hand", "head"]


def test_every_recipe_loads_and_says_what_it_needs():
    names = {r.stem for r in RECIPES}
    assert {"act", "diffusion", "smolvla", "pi05", "groot", "pick_place_act"} <= names
    for path in RECIPES:
        recipe = load_recipe(path)
        local = recipe.policy.get("type") in ("act", "diffusion")
        assert (recipe.hub_weights is None) == local, recipe.name
        if not local:
            assert "NEEDS HUB WEIGHTS" in path.read_text()
        dims = len(columns_of(recipe.action_groups, ACTION_NAMES)), len(columns_of(recipe.state_groups, STATE_NAMES))
        if recipe.name in ("smolvla", "pi05"):
            assert dims == (31, 31)  # their pretrained projections are 32 wide
        else:
            assert dims == (47, 47)
        assert recipe.serve.get("chunk") == 16 and recipe.serve.get("exec") == 8


def test_recipe_errors_name_the_file_and_field(tmp_path):
    cases = {
        "policy: {type: act}\nextras: 1\n": "unknown sections",
        "policy: {type: act, path: x}\n": "not both",
        "policy: {type: act}\nfeatures: {state: [legs]}\n": "unknown groups",
        "policy: [1]\n": "policy section",
        "policy: {type: act\n": "not valid YAML",
        "policy: {type: act}\nimages: {size: [95, 128]}\n": "images.size must be",
    }
    for text, message in cases.items():
        path = tmp_path / "r.yaml"
        path.write_text(text)
        with pytest.raises(RecipeError, match=message) as err:
            load_recipe(path)
        assert str(path) in str(err.value)


def test_floors_raise_tiny_spreads_and_keep_centres():
    stats = {"action": {"mean": [1.0, 2.0], "std": [0.0, 0.5], "min": [1.0, 0.0], "max": [1.0, 4.0], "q01": [0.99, 0.1], "q99": [1.01, 3.9]}}
    out = floored_stats(stats, 0.01, 0.1)["action"]
    assert out["std"] == [0.01, 0.5] and out["mean"] == [1.0, 2.0]
    assert out["min"] == pytest.approx([0.95, 0.0]) and out["max"] == pytest.approx([1.05, 4.0])
    assert out["q01"] == pytest.approx([0.95, 0.1]) and out["q99"] == pytest.approx([1.05, 3.9])
    assert stats["action"]["std"] == [0.0, 0.5]  # the input is not modified


@pytest.mark.slow
def test_an_upper_body_view_holds_just_those_columns_and_lerobot_loads_it(recorded, tmp_path):
    from lerobot.datasets import LeRobotDataset

    recipe = load_recipe(ROOT / "recipes/vla/smolvla.yaml")
    view = build_training_view(recorded["root"], tmp_path / "view", recipe)
    full = LeRobotDataset("omniclone/ci_sim", root=recorded["root"], video_backend="pyav")
    sub = LeRobotDataset("omniclone/ci_sim", root=view, video_backend="pyav")
    cols = columns_of(UPPER_BODY, STATE_NAMES)
    assert sub.features["observation.state"]["names"] == [STATE_NAMES[c] for c in cols] and tuple(sub.features["action"]["shape"]) == (31,)
    assert sub.num_frames == full.num_frames and sub.num_episodes == full.num_episodes
    a, b = full[17], sub[17]
    np.testing.assert_allclose(b["observation.state"].numpy(), a["observation.state"].numpy()[cols])
    np.testing.assert_allclose(b["action"].numpy(), a["action"].numpy()[cols])
    assert b["observation.images.head"].shape == a["observation.images.head"].shape
    assert len(sub.meta.stats["action"]["mean"]) == 31 and min(sub.meta.stats["action"]["std"]) >= 0.01
    modality = json.loads((view / "meta" / "modality.json").read_text())
    assert list(modality["state"]) == UPPER_BODY and modality["state"]["head"] == {**modality["state"]["head"], "start": 29, "end": 31}
    assert modality == view_modality(json.loads((recorded["root"] / "meta" / "modality.json").read_text()), recipe)


@pytest.mark.slow
def test_a_recipe_with_an_image_size_trains_on_resized_videos(recorded, tmp_path):
    from lerobot.datasets import LeRobotDataset

    recipe = load_recipe(ROOT / "recipes/vla/pick_place_act.yaml")
    assert recipe.image_size == (96, 128)
    view = build_training_view(recorded["root"], tmp_path / "view", recipe)
    assert not (view / "videos").is_symlink()
    full = LeRobotDataset("omniclone/ci_sim", root=recorded["root"], video_backend="pyav")
    small = LeRobotDataset("omniclone/ci_sim", root=view, video_backend="pyav")
    assert tuple(small.features["observation.images.head"]["shape"]) == (96, 128, 3)
    a, b = full[17]["observation.images.head"], small[17]["observation.images.head"]
    assert tuple(b.shape) == (3, 96, 128) and tuple(a.shape) == (3, 480, 640)
    # the same picture, area-averaged: close to the full frame pooled 5 x 5 (H.264 twice adds a little error)
    pooled = a.numpy().reshape(3, 96, 5, 128, 5).mean(axis=(2, 4))
    assert np.abs(pooled - b.numpy()).mean() < 0.03
    np.testing.assert_allclose(small[17]["observation.state"].numpy(), full[17]["observation.state"].numpy())


def test_hub_weight_recipes_stop_plainly_offline_and_show_the_command(tmp_path, capsys, monkeypatch):
    from omniclone.cli import main

    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf"))
    fake = tmp_path / "ds"
    assert main(["vla-train", "--recipe", str(ROOT / "recipes/vla/smolvla.yaml"), "--dataset", str(fake)]) == 2
    err = capsys.readouterr().err
    assert "lerobot/smolvla_base" in err and "cannot be downloaded here" in err
    recipe = load_recipe(ROOT / "recipes/vla/pi05.yaml")
    argv = lerobot_train_command(recipe, tmp_path / "view", tmp_path / "out", repo_id="omniclone/x", device="cuda")
    assert "--policy.path=lerobot/pi05_base" in argv and not any(a.startswith("--policy.type") for a in argv)
    assert "--policy.device=cuda" in argv and "--policy.push_to_hub=false" in argv and f"--dataset.root={tmp_path / 'view'}" in argv
    assert "--wandb.enable=false" in argv and "--steps=30000" in argv
    assert main(["vla-train", "--recipe", str(ROOT / "recipes/vla/act.yaml"), "--dataset", str(fake)]) == 2
    assert "not a LeRobot dataset" in capsys.readouterr().err


def test_a_subset_checkpoint_maps_onto_the_robot_command(tmp_path):
    """A policy trained on the upper body: its 31 columns land in the right places, the legs keep the plan in force."""
    names = group_names(UPPER_BODY)
    path = untrained_act_checkpoint(tmp_path / "act", chunk_size=12, state_names=names, action_names=names, image_shape=(48, 64))
    policy = LeRobotChunkPolicy(path, "cpu", threads=1)
    assert policy.action_names == names and policy.chunk_size == 12 and policy.observation_offsets == (0,)
    obs = PolicyObservation(0, 0.0, [np.linspace(-1, 1, STATE_DIM)], [np.zeros((480, 640, 3), np.uint8)], "wave")
    chunk = policy.predict_chunk(obs)  # the 480x640 camera image is resized to the policy's 48x64
    assert chunk.shape == (12, 31) and np.isfinite(chunk).all()
    space = ActionSpace(policy.action_names)
    fill = command_plan_vector(np.zeros(STATE_DIM) + 0.5)
    plan = space.expand(chunk, fill)
    np.testing.assert_allclose(plan[:, :12], 0.5)  # legs: not predicted, they continue the fill
    np.testing.assert_allclose(plan[:, slice(*GROUPS["left_arm"])], chunk[:, 3:10])
