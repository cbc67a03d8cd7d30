"""`omniclone dataset export --format groot`: the session's lerobot-record dataset, checked against the layout
Isaac-GR00T's LeRobotEpisodeLoader reads (its rules restated in `check_loader_layout`, not its code)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import av
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from omniclone.collect.groot_export import ExportError, export_groot
from omniclone.collect.layout import GR00T_TASK_KEY, GR00T_VIDEO_NAME, GROUPS, VIDEO_KEY, modality

# The loader's rules (Isaac-GR00T gr00t/data/dataset/lerobot_episode_loader.py, N1.6 and later), as a checklist:
# - meta/info.json: "data_path" and "video_path" are str.format patterns over episode_chunk, episode_index (and
#   video_key); "chunks_size" gives episode_chunk = episode_index // chunks_size; "fps"; "features" holds every
#   video original_key;
# - meta/episodes.jsonl: one JSON object per line with "episode_index", "length", "tasks" (list of text);
# - meta/tasks.jsonl: {"task_index", "task"} per line;
# - meta/modality.json: state/action groups {start, end, original_key}, video {name: {original_key}}, annotation
#   {key: {original_key}} (the column of task indices); language keys are "annotation.<key>";
# - meta/stats.json: stats[original_key][stat] sliced by [start:end] for every stat present;
# - each episode's parquet: columns original_key (cells: arrays, sliced per group) and the annotation column
#   (task indices into tasks.jsonl), at least "length" rows; each video: one frame per row (indices 0..length-1).
LOADER_INFO_FIELDS = {"codebase_version", "robot_type", "total_episodes", "total_frames", "total_tasks", "total_videos",
                      "total_chunks", "chunks_size", "fps", "splits", "data_path", "video_path", "features"}


def check_loader_layout(root: Path) -> list[str]:
    """What Isaac-GR00T's loader would trip over in `root`; [] when every rule holds."""
    problems = []
    meta = root / "meta"
    for name in ("info.json", "episodes.jsonl", "tasks.jsonl", "modality.json", "stats.json"):
        if not (meta / name).is_file():
            return [f"meta/{name} missing"]
    info = json.loads((meta / "info.json").read_text())
    if missing := LOADER_INFO_FIELDS - set(info):
        problems.append(f"info.json lacks {sorted(missing)}")
    if info.get("codebase_version") != "v2.1":
        problems.append(f"codebase_version {info.get('codebase_version')}")
    episodes = [json.loads(line) for line in (meta / "episodes.jsonl").read_text().splitlines()]
    tasks = {t["task_index"]: t["task"] for t in map(json.loads, (meta / "tasks.jsonl").read_text().splitlines())}
    mod = json.loads((meta / "modality.json").read_text())
    stats = json.loads((meta / "stats.json").read_text())
    if [e["episode_index"] for e in episodes] != list(range(info["total_episodes"])):
        problems.append("episodes.jsonl does not list episodes 0..total_episodes-1 in order")
    if sum(e["length"] for e in episodes) != info["total_frames"]:
        problems.append("episode lengths do not add up to total_frames")
    if info["total_chunks"] != -(-info["total_episodes"] // info["chunks_size"]):
        problems.append("total_chunks disagrees with chunks_size")
    for section in ("state", "action"):
        for group, part in mod[section].items():
            key = part.get("original_key", "observation.state" if section == "state" else "action")
            for stat, values in stats[key].items():
                if len(values[part["start"]:part["end"]]) != part["end"] - part["start"]:
                    problems.append(f"stats.json {key}.{stat} cannot be sliced for {section}.{group}")
    for name, part in mod["video"].items():
        if part.get("original_key", f"observation.images.{name}") not in info["features"]:
            problems.append(f"video {name}: original_key not a feature")
    for e in episodes:
        i, n = e["episode_index"], e["length"]
        if not (isinstance(e["tasks"], list) and all(isinstance(t, str) for t in e["tasks"])):
            problems.append(f"episode {i}: tasks is not a list of text")
        chunk = i // info["chunks_size"]
        data = root / info["data_path"].format(episode_chunk=chunk, episode_index=i)
        if not data.is_file():
            problems.append(f"{data.relative_to(root)} missing")
            continue
        df = pd.read_parquet(data)
        if len(df) < n:
            problems.append(f"{data.name}: {len(df)} rows, episodes.jsonl says {n}")
        for section in ("state", "action"):
            for group, part in mod[section].items():
                cell = df[part["original_key"]].iloc[0]
                if not isinstance(cell, np.ndarray) or len(cell[part["start"]:part["end"]]) != part["end"] - part["start"]:
                    problems.append(f"{data.name}: {section}.{group} cannot be sliced from {part['original_key']}")
        for key, part in mod["annotation"].items():
            if not df[part["original_key"]].map(lambda t: t in tasks).all():
                problems.append(f"{data.name}: annotation.{key} holds task indices not in tasks.jsonl")
        for name, part in mod["video"].items():
            video = root / info["video_path"].format(episode_chunk=chunk, video_key=part["original_key"], episode_index=i)
            if not video.is_file():
                problems.append(f"{video.relative_to(root)} missing")
                continue
            with av.open(str(video)) as container:
                frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
            shape = tuple(info["features"][part["original_key"]]["shape"])
            if len(frames) < n or frames[0].shape != shape:
                problems.append(f"{video.name}: {len(frames)} frames of {frames[0].shape}, need {n} of {shape}")
    return problems


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def exported(recorded, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("groot_export") / "groot"
    export_groot(recorded["root"], out)
    return out


def test_an_exported_recording_passes_the_loader_layout_check(recorded, exported):
    src = recorded["root"]
    assert check_loader_layout(exported) == []
    info = json.loads((exported / "meta" / "info.json").read_text())
    src_info = json.loads((src / "meta" / "info.json").read_text())
    assert info["data_path"] == "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
    assert info["video_path"] == "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"
    assert (info["total_episodes"], info["total_frames"], info["fps"], info["robot_type"]) == (
        src_info["total_episodes"], src_info["total_frames"], 50, "omniclone_g1")
    assert info["total_videos"] == info["total_episodes"] and info["splits"] == {"train": f"0:{info['total_episodes']}"}
    assert info["features"][VIDEO_KEY]["info"]["video.is_depth_map"] is False
    # the modality file unchanged; the names the loader looks up in it are omniclone_g1's
    assert (exported / "meta" / "modality.json").read_text() == (src / "meta" / "modality.json").read_text()
    mod = json.loads((exported / "meta" / "modality.json").read_text())
    assert mod == json.loads(json.dumps(modality())) and list(mod["state"]) == list(GROUPS)
    assert mod["video"][GR00T_VIDEO_NAME]["original_key"] == VIDEO_KEY and GR00T_TASK_KEY in mod["annotation"]
    # statistics: the recording's, per dimension
    stats, src_stats = (json.loads((root / "meta" / "stats.json").read_text()) for root in (exported, src))
    assert "count" not in stats["action"] and stats["action"]["mean"] == src_stats["action"]["mean"]
    assert all(len(v) == 47 for key in ("action", "observation.state") for v in stats[key].values())
    episodes = [json.loads(line) for line in (exported / "meta" / "episodes.jsonl").read_text().splitlines()]
    ep_stats = [json.loads(line) for line in (exported / "meta" / "episodes_stats.jsonl").read_text().splitlines()]
    assert [s["episode_index"] for s in ep_stats] == [e["episode_index"] for e in episodes]
    assert set(ep_stats[0]["stats"]["action"]) == {"min", "max", "mean", "std", "count"}
    assert ep_stats[0]["stats"]["action"]["count"] == [episodes[0]["length"]]
    # every row and every video frame as recorded
    rows = pd.concat([pd.read_parquet(p) for p in sorted((src / "data").glob("*/*.parquet"))], ignore_index=True)
    for e in episodes:
        i = e["episode_index"]
        df = pd.read_parquet(exported / "data" / "chunk-000" / f"episode_{i:06d}.parquet")
        expected = rows[rows["episode_index"] == i].reset_index(drop=True)
        assert len(df) == e["length"] == len(expected) and list(df.columns) == list(expected.columns)
        np.testing.assert_array_equal(np.stack(df["action"]), np.stack(expected["action"]))
        np.testing.assert_array_equal(np.stack(df["observation.state"]), np.stack(expected["observation.state"]))
        assert df["index"].tolist() == expected["index"].tolist() and df["frame_index"].tolist() == list(range(e["length"]))
        assert e["tasks"] == ["stand and turn in place"]
        video = exported / "videos" / "chunk-000" / VIDEO_KEY / f"episode_{i:06d}.mp4"
        assert _sha(video) == _sha(src / "videos" / VIDEO_KEY / "chunk-000" / f"file-{i:03d}.mp4")
    assert pq.read_schema(exported / "data" / "chunk-000" / "episode_000000.parquet").field("action").type.list_size == 47


def test_the_layout_check_catches_what_the_loader_would_trip_over(exported, tmp_path):
    import shutil

    broken = tmp_path / "broken"
    shutil.copytree(exported, broken)
    (broken / "videos" / "chunk-000" / VIDEO_KEY / "episode_000001.mp4").unlink()
    info = json.loads((broken / "meta" / "info.json").read_text())
    info["total_frames"] += 1
    (broken / "meta" / "info.json").write_text(json.dumps(info))
    assert check_loader_layout(broken) == ["episode lengths do not add up to total_frames",
                                           f"videos/chunk-000/{VIDEO_KEY}/episode_000001.mp4 missing"]
    (broken / "meta" / "episodes.jsonl").unlink()
    assert check_loader_layout(broken) == ["meta/episodes.jsonl missing"]


def test_export_refuses_an_existing_folder_and_a_folder_that_is_no_dataset(recorded, exported, tmp_path, capsys):
    from omniclone.cli import main

    with pytest.raises(ExportError, match="exists: choose a new folder"):
        export_groot(recorded["root"], exported)
    with pytest.raises(ExportError, match="is not a complete LeRobot v3.0 dataset"):
        export_groot(tmp_path, tmp_path / "out")
    out = tmp_path / "via_cli"
    assert main(["dataset", "export", "--format", "groot", str(recorded["root"]), str(out), "--chunk", "30"]) == 0
    printed = capsys.readouterr().out
    assert "in Isaac-GR00T's LeRobot v2.1 layout" in printed and f"--modality-config-path {out.resolve()}/omniclone_g1_config.py" in printed
    assert check_loader_layout(out) == [] and not (tmp_path / "via_cli.partial").exists()
    assert main(["dataset", "export", "--format", "groot", str(recorded["root"]), str(out)]) == 2
    assert "exists: choose a new folder" in capsys.readouterr().err


def test_the_isaac_gr00t_config_file_registers_the_dataset_modality(recorded, tmp_path, monkeypatch):
    """The written --modality-config-path file, run against stand-ins of the four gr00t names it imports."""
    import sys
    import types
    from dataclasses import dataclass

    from omniclone.vla.groot_protocol import omniclone_modality

    registered = {}

    @dataclass
    class ModalityConfig:
        delta_indices: list
        modality_keys: list
        action_configs: list | None = None

    stand_ins = {
        "gr00t.configs.data.embodiment_configs": {"register_modality_config": lambda cfg, embodiment_tag: registered.update({embodiment_tag: cfg})},
        "gr00t.data.embodiment_tags": {"EmbodimentTag": types.SimpleNamespace(NEW_EMBODIMENT="new_embodiment")},
        "gr00t.data.types": {"ActionConfig": dict, "ModalityConfig": ModalityConfig,
                             "ActionFormat": types.SimpleNamespace(DEFAULT="DEFAULT"), "ActionType": types.SimpleNamespace(NON_EEF="NON_EEF"),
                             "ActionRepresentation": types.SimpleNamespace(ABSOLUTE="ABSOLUTE")},
    }
    for name in ("gr00t", "gr00t.configs", "gr00t.configs.data", "gr00t.data", *stand_ins):
        module = types.ModuleType(name)
        module.__dict__.update(stand_ins.get(name, {}))
        monkeypatch.setitem(sys.modules, name, module)
    from omniclone.cli import main

    out = tmp_path / "groot"
    assert main(["dataset", "export", "--format", "groot", str(recorded["root"]), str(out), "--chunk", "30"]) == 0
    exec(compile((out / "omniclone_g1_config.py").read_text(), "omniclone_g1_config.py", "exec"), {})
    config = registered["new_embodiment"]
    for name, spec in omniclone_modality(30).items():
        assert (config[name].delta_indices, config[name].modality_keys) == (spec.delta_indices, spec.modality_keys)
    assert config["action"].action_configs == [{"rep": "ABSOLUTE", "type": "NON_EEF", "format": "DEFAULT"}] * len(GROUPS)
    mod = json.loads((out / "meta" / "modality.json").read_text())
    assert config["state"].modality_keys == list(mod["state"]) and config["video"].modality_keys == list(mod["video"])
    assert config["language"].modality_keys == [f"annotation.{k}" for k in mod["annotation"]]


def test_vla_train_with_isaac_gr00t_exports_and_prints_the_post_training_command(recorded, tmp_path, capsys):
    import omniclone
    from omniclone.cli import main

    recipe = Path(omniclone.__file__).resolve().parents[1] / "recipes" / "vla" / "groot.yaml"
    out = tmp_path / "run"
    argv = ["vla-train", "--recipe", str(recipe), "--dataset", str(recorded["root"]), "--output", str(out), "--trainer", "isaac-gr00t"]
    assert main([*argv, "--steps", "500", "--dry-run"]) == 0
    err = capsys.readouterr().err
    dataset = (out / "dataset").resolve()
    assert check_loader_layout(dataset) == [] and (dataset / "omniclone_g1_config.py").is_file()
    command = err.strip().splitlines()[-1]
    assert command == (
        f"(cd ISAAC_GR00T_DIR && python gr00t/experiment/launch_finetune.py --dataset-path={dataset} "
        f"--modality-config-path={dataset}/omniclone_g1_config.py --output-dir={(out / 'train').resolve()} --embodiment-tag=NEW_EMBODIMENT "
        "--num-gpus=1 --base-model-path=nvidia/GR00T-N1.6-3B --max-steps=500 --global-batch-size=32 --save-steps=5000 "
        "--save-total-limit=4 --dataloader-num-workers=4 --no-tune-llm --no-tune-visual --tune-projector --tune-diffusion-model)")
    # without a clone of Isaac-GR00T it says what it needs, before exporting anything
    assert main([*argv[:-4], "--output", str(tmp_path / "run2"), "--trainer", "isaac-gr00t", "--isaac-gr00t-dir", str(tmp_path)]) == 2
    assert f"{tmp_path} has no gr00t/experiment/launch_finetune.py" in capsys.readouterr().err and not (tmp_path / "run2").exists()
