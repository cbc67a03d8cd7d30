"""Post-training on OmniClone datasets: recipes, the dataset view LeRobot trains on, the `lerobot-train` command.

A recipe (`recipes/vla/*.yaml`) names a LeRobot policy type and its settings, the training options,
which body-part groups of `meta/modality.json` the policy sees and predicts, and the normalisation
floors. `omniclone vla-train` checks the dataset, builds a *view* of it and runs `lerobot-train` on
the view:

- normalisation: LeRobot normalises each feature dimension with the dataset statistics. A dimension
  that barely moves in the demonstrations (a quaternion component while standing, a hand never
  used, the head) gets a tiny std and its sensor noise is blown up ~1e4 times at inference. The
  view's `meta/stats.json` raises every std to at least `std_floor` and widens every min/max and
  quantile range to at least `range_floor` about its centre; the policy trains and runs with those
  statistics (they are saved in the checkpoint's processors);
- features: a recipe may keep only some groups (VLAs with a 32-dim state/action limit, SmolVLA and
  pi0.5, take the 31 upper-body dimensions): the view's parquet files, `info.json`, statistics and
  `modality.json` hold just those columns, in the dataset's order;
- images: a recipe may set `images.size: [H, W]`: the view's videos are then copies of the dataset's with
  every frame area-averaged to that size (a vision policy a CPU can train and serve), and `vla-serve`
  resizes the live camera the same way;
- the videos (unless resized) and unchanged data files are symbolic links to the dataset; nothing of it is modified.

After training, every checkpoint gets `omniclone_features.json` naming its state and action columns,
which `vla-serve` reads to map the policy onto the robot's command.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from omniclone.collect.layout import ACTION_NAMES, GROUPS, STATE_NAMES
from omniclone.vla.lerobot_policy import ACTION_KEY, FEATURES_FILE, STATE_KEY

RECIPE_KEYS = frozenset({"name", "description", "policy", "train", "features", "normalization", "hub_weights", "serve", "notes", "images",
                         "isaac_gr00t"})
ISAAC_GR00T_FINETUNE: str = "gr00t/experiment/launch_finetune.py"  # Isaac-GR00T's post-training entry (N1.6 and later)
STAT_KEYS_RANGES = (("min", "max"), ("q01", "q99"), ("q10", "q90"))


class RecipeError(ValueError):
    """A recipe or dataset that cannot be trained on (the message names the file and field)."""


@dataclass
class Recipe:
    path: Path
    name: str
    policy: dict[str, Any]
    train: dict[str, Any] = field(default_factory=dict)
    state_groups: list[str] = field(default_factory=lambda: list(GROUPS))
    action_groups: list[str] = field(default_factory=lambda: list(GROUPS))
    std_floor: float = 0.01
    range_floor: float = 0.02
    hub_weights: str | None = None
    serve: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    isaac_gr00t: dict[str, Any] = field(default_factory=dict)  # launch_finetune.py options (`vla-train --trainer isaac-gr00t`)
    image_size: tuple[int, int] | None = None  # images.size: the view's videos resized to (H, W); None: as recorded

    @property
    def policy_type(self) -> str:
        return str(self.policy.get("type") or f"pretrained {self.policy['path']}")


def _groups(value: Any, path: Path, key: str) -> list[str]:
    if value in (None, "all"):
        return list(GROUPS)
    if not isinstance(value, list) or not value:
        raise RecipeError(f"{path}: features.{key} must be 'all' or a list of groups of {', '.join(GROUPS)}")
    unknown = [g for g in value if g not in GROUPS]
    if unknown:
        raise RecipeError(f"{path}: features.{key} names unknown groups {unknown}; expected groups of {', '.join(GROUPS)}")
    return sorted(value, key=list(GROUPS).index)  # the dataset's column order


def _image_size(value: Any, path: Path) -> tuple[int, int] | None:
    if value is None:
        return None
    if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, int) and v > 0 and v % 2 == 0 for v in value)):
        raise RecipeError(f"{path}: images.size must be [HEIGHT, WIDTH], two positive even integers (H.264), got {value!r}")
    return int(value[0]), int(value[1])


def load_recipe(path: str | Path) -> Recipe:
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise RecipeError(f"{path}: cannot read the recipe ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise RecipeError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise RecipeError(f"{path}: expected a mapping with a 'policy' section")
    unknown = sorted(set(data) - RECIPE_KEYS)
    if unknown:
        raise RecipeError(f"{path}: unknown sections {unknown}; expected {sorted(RECIPE_KEYS)}")
    policy = data.get("policy")
    if not isinstance(policy, dict) or ("type" in policy) == ("path" in policy):
        raise RecipeError(
            f"{path}: the policy section needs either type (a LeRobot policy type trained from scratch: act, diffusion, "
            "groot, ...) or path (pretrained weights to fine-tune, e.g. lerobot/smolvla_base), not both"
        )
    for section in ("train", "serve", "normalization", "features", "isaac_gr00t", "images"):
        if not isinstance(data.get(section) or {}, dict):
            raise RecipeError(f"{path}: {section} must be a mapping")
    features = data.get("features") or {}
    norm = data.get("normalization") or {}
    recipe = Recipe(
        path=path,
        name=str(data.get("name") or path.stem),
        policy=dict(policy),
        train=dict(data.get("train") or {}),
        state_groups=_groups(features.get("state", "all"), path, "state"),
        action_groups=_groups(features.get("action", "all"), path, "action"),
        std_floor=float(norm.get("std_floor", 0.01)),
        range_floor=float(norm.get("range_floor", 0.02)),
        hub_weights=data.get("hub_weights"),
        serve=dict(data.get("serve") or {}),
        description=str(data.get("description") or ""),
        isaac_gr00t=dict(data.get("isaac_gr00t") or {}),
        image_size=_image_size((data.get("images") or {}).get("size"), path),
    )
    if recipe.std_floor < 0 or recipe.range_floor < 0:
        raise RecipeError(f"{path}: normalization floors must be >= 0")
    return recipe


def columns_of(groups: list[str], names: tuple[str, ...]) -> np.ndarray:
    """Indices into `names` (the 47 state or action names) of the groups, in vector order."""
    return np.concatenate([np.arange(*GROUPS[g]) for g in groups]).astype(np.int64) if groups else np.zeros(0, np.int64)


# -- the dataset --------------------------------------------------------------------------------------


def check_dataset(root: Path) -> dict:
    """The dataset's info.json, after checking it is an omniclone_g1 dataset LeRobot can train on."""
    info_path = root / "meta" / "info.json"
    if not info_path.is_file():
        raise RecipeError(f"{root}: not a LeRobot dataset (no meta/info.json)")
    info = json.loads(info_path.read_text())
    features = info.get("features", {})
    for key, expected in ((STATE_KEY, STATE_NAMES), (ACTION_KEY, ACTION_NAMES)):
        names = features.get(key, {}).get("names")
        if names != list(expected):
            raise RecipeError(
                f"{info_path}: features.{key}.names is {None if names is None else f'{len(names)} names'}; expected the "
                f"{len(expected)} names of omniclone_g1 (record with --robot.type=omniclone_g1)"
            )
    if not (root / "meta" / "stats.json").is_file():
        raise RecipeError(f"{root}: no meta/stats.json (LeRobot writes it when recording finishes)")
    return info


def floored_stats(stats: dict, std_floor: float, range_floor: float, keys: tuple[str, ...] = (STATE_KEY, ACTION_KEY)) -> dict:
    """Statistics with every std >= std_floor and every range (min/max, quantiles) >= range_floor wide."""
    out = json.loads(json.dumps(stats))
    for key in keys:
        if key not in out:
            continue
        s = out[key]
        if "std" in s:
            s["std"] = np.maximum(np.asarray(s["std"], dtype=np.float64), std_floor).tolist()
        for lo_key, hi_key in STAT_KEYS_RANGES:
            if lo_key in s and hi_key in s:
                lo, hi = np.asarray(s[lo_key], dtype=np.float64), np.asarray(s[hi_key], dtype=np.float64)
                centre, half = 0.5 * (lo + hi), np.maximum(0.5 * (hi - lo), 0.5 * range_floor)
                s[lo_key], s[hi_key] = (centre - half).tolist(), (centre + half).tolist()
    return out


def _select_stats(stats: dict, key: str, columns: np.ndarray) -> None:
    for stat, value in stats.get(key, {}).items():
        arr = np.asarray(value)
        if arr.ndim >= 1 and arr.shape[-1] == len(STATE_NAMES):
            stats[key][stat] = arr[..., columns].tolist()


def _select_list_column(table, name: str, columns: np.ndarray):
    import pyarrow as pa

    col = table.column(name).combine_chunks()
    width = col.type.list_size
    values = col.flatten().to_numpy(zero_copy_only=False).reshape(-1, width)[:, columns]
    new = pa.FixedSizeListArray.from_arrays(pa.array(values.ravel(), type=col.type.value_type), len(columns))
    return table.set_column(table.schema.get_field_index(name), name, new)


def _select_episode_stats(table, key: str, columns: np.ndarray):
    import pyarrow as pa

    for i, name in enumerate(table.column_names):
        if name.startswith(f"stats/{key}/"):
            rows = table.column(name).to_pylist()
            if rows and isinstance(rows[0], list) and len(rows[0]) == len(STATE_NAMES):
                table = table.set_column(i, name, pa.array([list(np.asarray(r)[columns]) for r in rows], type=table.schema.field(i).type))
    return table


def build_training_view(root: Path, view: Path, recipe: Recipe) -> Path:
    """The dataset as the recipe trains on it (see the module docstring); returns the view's root."""
    import pyarrow.parquet as pq

    from omniclone.collect.layout import modality as recorded_modality

    info = check_dataset(root)
    state_cols = columns_of(recipe.state_groups, STATE_NAMES)
    action_cols = columns_of(recipe.action_groups, ACTION_NAMES)
    subset = len(state_cols) != len(STATE_NAMES) or len(action_cols) != len(ACTION_NAMES)
    if view.exists():
        shutil.rmtree(view)
    (view / "meta").mkdir(parents=True)
    for item in (root / "meta").iterdir():
        if item.name not in ("info.json", "stats.json", "modality.json", "episodes"):
            (shutil.copytree if item.is_dir() else shutil.copy2)(item, view / "meta" / item.name)
    stats = floored_stats(json.loads((root / "meta" / "stats.json").read_text()), recipe.std_floor, recipe.range_floor)
    if (root / "videos").exists() and recipe.image_size is not None:
        from omniclone.vla.downscale import downscale_videos

        info = downscale_videos(root, view, info, recipe.image_size)
    elif (root / "videos").exists():
        os.symlink((root / "videos").resolve(), view / "videos")
    episodes_src = root / "meta" / "episodes"
    if not subset:
        os.symlink((root / "data").resolve(), view / "data")
        if episodes_src.exists():
            shutil.copytree(episodes_src, view / "meta" / "episodes")
    else:
        for src in sorted((root / "data").rglob("*.parquet")):
            dst = view / "data" / src.relative_to(root / "data")
            dst.parent.mkdir(parents=True, exist_ok=True)
            table = pq.read_table(src)
            table = _select_list_column(_select_list_column(table, STATE_KEY, state_cols), ACTION_KEY, action_cols)
            pq.write_table(table.replace_schema_metadata(None), dst)
        for src in sorted(episodes_src.rglob("*.parquet")) if episodes_src.exists() else []:
            dst = view / "meta" / "episodes" / src.relative_to(episodes_src)
            dst.parent.mkdir(parents=True, exist_ok=True)
            table = _select_episode_stats(_select_episode_stats(pq.read_table(src), STATE_KEY, state_cols), ACTION_KEY, action_cols)
            pq.write_table(table, dst)
        _select_stats(stats, STATE_KEY, state_cols)
        _select_stats(stats, ACTION_KEY, action_cols)
        for key, cols, names in ((STATE_KEY, state_cols, STATE_NAMES), (ACTION_KEY, action_cols, ACTION_NAMES)):
            info["features"][key]["shape"] = [len(cols)]
            info["features"][key]["names"] = [names[c] for c in cols]
    (view / "meta" / "info.json").write_text(json.dumps(info, indent=4))
    (view / "meta" / "stats.json").write_text(json.dumps(stats, indent=4))
    (view / "meta" / "modality.json").write_text(json.dumps(view_modality(recorded_modality(), recipe), indent=4))
    return view


def view_modality(recorded: dict, recipe: Recipe) -> dict:
    """modality.json of the view: the kept groups, their slices renumbered in the kept vectors."""
    out = json.loads(json.dumps(recorded))
    for section, groups in (("state", recipe.state_groups), ("action", recipe.action_groups)):
        start = 0
        entries = {}
        for g in groups:
            entry = dict(recorded[section][g])
            width = entry["end"] - entry["start"]
            entry["start"], entry["end"] = start, start + width
            start += width
            entries[g] = entry
        out[section] = entries
    return out


def feature_names(view: Path) -> dict[str, list[str]]:
    info = json.loads((view / "meta" / "info.json").read_text())
    return {key: info["features"][key]["names"] for key in (STATE_KEY, ACTION_KEY)}


# -- the command -------------------------------------------------------------------------------------


def _cli_value(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (dict, list)):
        return json.dumps(value)
    return str(value)


def lerobot_train_command(recipe: Recipe, view: Path, output_dir: Path, *, repo_id: str, device: str | None = None,
                          overrides: dict[str, Any] | None = None, extra: list[str] | None = None) -> list[str]:
    """The `lerobot-train` argument list for a recipe on a dataset view."""
    exe = Path(sys.executable).parent / "lerobot-train"
    policy = dict(recipe.policy)
    if device:
        policy["device"] = device
    policy.setdefault("push_to_hub", False)
    train = {"num_workers": 2, "wandb.enable": False, **recipe.train, **(overrides or {})}
    argv = [str(exe if exe.exists() else "lerobot-train"), f"--dataset.repo_id={repo_id}", f"--dataset.root={view}",
            "--dataset.video_backend=pyav"]
    argv += [f"--policy.{k}={_cli_value(v)}" for k, v in policy.items()]
    argv += [f"--{k}={_cli_value(v)}" for k, v in train.items()]
    argv.append(f"--output_dir={output_dir}")
    return argv + list(extra or [])


def isaac_gr00t_command(recipe: Recipe, dataset: Path, config_file: Path, output_dir: Path, *, python: str = "python",
                        overrides: dict[str, Any] | None = None, extra: list[str] | None = None) -> list[str]:
    """Isaac-GR00T's `launch_finetune.py` argument list (run in a clone of Isaac-GR00T) for a recipe's `isaac_gr00t`
    section on an exported dataset (`omniclone dataset export --format groot`): keys become --kebab-case options,
    true / false become --flag / --no-flag (its tyro command line)."""
    if not recipe.isaac_gr00t:
        raise RecipeError(f"{recipe.path}: no isaac_gr00t section (the launch_finetune.py options)")
    options = {"embodiment_tag": "NEW_EMBODIMENT", "num_gpus": 1, **recipe.isaac_gr00t, **(overrides or {})}
    argv = [python, ISAAC_GR00T_FINETUNE, f"--dataset-path={dataset}", f"--modality-config-path={config_file}",
            f"--output-dir={output_dir}"]
    for key, value in options.items():
        flag = key.replace("_", "-")
        if isinstance(value, bool):
            argv.append(f"--{flag}" if value else f"--no-{flag}")
        else:
            argv.append(f"--{flag}={value}")
    return argv + list(extra or [])


def hub_weights_available(repo_id: str) -> bool:
    """Whether a Hub model is already in the local Hugging Face cache (nothing is downloaded)."""
    try:
        from huggingface_hub import snapshot_download

        snapshot_download(repo_id, local_files_only=True)
    except Exception:  # noqa: BLE001 - any failure means: not available offline
        return False
    return True


def write_feature_files(train_dir: Path, names: dict[str, list[str]]) -> list[Path]:
    """`omniclone_features.json` in every checkpoint lerobot-train wrote under train_dir."""
    written = []
    for model in sorted(train_dir.glob("checkpoints/*/pretrained_model")):
        path = model / FEATURES_FILE
        path.write_text(json.dumps(names, indent=2))
        written.append(path)
    return written
