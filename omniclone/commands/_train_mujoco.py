"""`omniclone train-tracker --backend mujoco`: DAgger distillation, then PPO fine-tuning, on batched MuJoCo C (CPU).

Settings come from the recipe's `training:` section (see recipes/tracker/cpu.yaml; PPO's in its
`finetune:` sub-section), overridden by the command line. Generator suites the recipe names (`generate_suites`, OmniBench seeds other than
the evaluation's 0) are built first when they are missing.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

from omniclone.commands import CommandError

EVALUATION_SEED = 0  # OmniBench's evaluation suite; never trained on
_COMMAND_KEYS = {"backend", "stage", "generate_suites", "suite_root", "finetune"}


def _resolve_spec(spec: str, base: Path) -> str:
    """A teacher spec with its file made relative to `base` (the recipe's folder) when it is relative."""
    kind, sep, rest = spec.partition(":")
    if not sep:
        kind, rest = "", spec
    path, q, query = rest.partition("?")
    p = Path(path)
    if not p.is_absolute() and not p.exists():
        p = base / p
    return (f"{kind}:" if kind else "") + str(p) + (f"?{query}" if q else "")


def _generate_suites(seeds: list[int], root: Path) -> None:
    from omniclone.bench.builder import build_suite

    for seed in seeds:
        if int(seed) == EVALUATION_SEED:
            raise CommandError(f"training.generate_suites: seed {EVALUATION_SEED} is OmniBench's evaluation suite; train on other seeds")
        out = root / f"seed{int(seed)}"
        if (out / "manifest.json").is_file():
            continue
        print(f"building the training suite {out} (OmniBench generator, seed {seed})")
        build_suite(out, int(seed))


def _run_dir(args, recipe: Path, suffix: str = "") -> Path:
    from omniclone.train.distill import latest_checkpoint

    if args.resume:
        run_dir = Path(args.resume)
        if run_dir.is_file():
            run_dir = run_dir.parent
        if latest_checkpoint(run_dir) is None:
            raise CommandError(f"--resume {args.resume}: no model_*.pt checkpoint there")
        return run_dir
    name = time.strftime("%Y-%m-%d_%H-%M-%S") + (f"_{args.run_name}" if args.run_name else "")
    return Path(args.log_root) / (recipe.stem + suffix) / name


def _settings(cls, section: dict, where: str, reserved: set[str], args) -> dict:
    """A config dataclass's fields from a recipe section, with the command line's overrides."""
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(section) - fields - _COMMAND_KEYS)
    if unknown:
        raise CommandError(f"{where}.{unknown[0]} is not a setting of the mujoco back-end (known: {sorted(fields - reserved)})")
    settings = {k: v for k, v in section.items() if k in fields - reserved}
    for key in ("head_dims", "critic_dims"):
        if key in settings:
            settings[key] = tuple(settings[key])
    overrides = {"num_envs": args.num_envs, "iterations": args.iterations, "save_interval": args.save_interval, "max_minutes": args.max_minutes}
    settings.update({k: v for k, v in overrides.items() if v is not None})
    settings.update(threads=args.threads, seed=args.seed)
    if args.no_randomization:
        settings["randomize"] = False
    return settings


def _launch(cls, train, recipe: Path, training: dict, where: str, resume: bool, **fields) -> int:
    """Build the run's config, check it, build the recipe's suites and library, and train; errors in one line."""
    from omniclone.train.command import load_library

    base = recipe.resolve().parent
    try:
        cfg = cls(motion=str(recipe), **fields)
    except TypeError as exc:
        raise CommandError(f"{recipe}: {where} settings: {exc}") from exc
    if cfg.num_envs < 1 or cfg.iterations < 1:
        raise CommandError("--num-envs and --iterations must be >= 1")
    try:
        if training.get("generate_suites"):
            root = Path(str(training.get("suite_root", "outputs/train_suites")))
            _generate_suites(list(training["generate_suites"]), root if root.is_absolute() else base / root)
        library = load_library(recipe)
        print(f"motion library: {len(library.clips)} clips, {sum(c.duration for c in library.clips) / 60:.1f} min")
        path = train(cfg, library.clips, library.weights, resume=resume)
    except (FileNotFoundError, ValueError) as exc:
        raise CommandError(str(exc)) from exc
    print(f"run directory: {cfg.run_dir}\nstudent: {path}")
    return 0


def run_finetune(args, training: dict) -> int:
    """PPO fine-tuning of a distilled student (`--stage finetune`), settings in the recipe's training.finetune."""
    from omniclone.train.finetune import FinetuneConfig, finetune

    recipe = Path(args.recipe)
    base = recipe.resolve().parent
    section = dict(training.get("finetune") or {})
    recipe_init = section.pop("init", None)  # relative to the recipe's folder
    init = args.init or (str(base / recipe_init) if recipe_init and not Path(recipe_init).is_absolute() else recipe_init)
    if not init and not args.resume:
        raise CommandError("--stage finetune needs --init RUN (a distillation run directory or its model_*.pt), or training.finetune.init")
    settings = _settings(FinetuneConfig, section, f"{recipe}: training.finetune", {"motion", "init", "run_dir"}, args)
    run_dir = _run_dir(args, recipe, "_finetune")
    if args.resume and not init:
        saved = json.loads((run_dir / "config.json").read_text())
        init = saved["init"]
    if not Path(init).exists():
        raise CommandError(f"--init {init}: no such run directory or checkpoint")
    return _launch(FinetuneConfig, finetune, recipe, training, "training.finetune", bool(args.resume), init=str(init), run_dir=str(run_dir),
                   **settings)


def run_mujoco(args, training: dict) -> int:
    from omniclone.train.distill import DistillConfig, distill

    recipe = Path(args.recipe)
    base = recipe.resolve().parent
    stage = args.stage or training.get("stage", "student")
    if stage == "finetune":
        return run_finetune(args, training)
    if stage != "student":
        raise CommandError("--backend mujoco distils a student (--stage student) and fine-tunes it (--stage finetune); "
                           "PPO for a privileged teacher runs on --backend mjlab")
    settings = _settings(DistillConfig, training, f"{recipe}: training", {"motion", "teacher", "run_dir"}, args)
    teacher = args.teacher or training.get("teacher")
    if not teacher:
        raise CommandError("--backend mujoco needs a teacher: --teacher twist2:FILE.onnx[?drift=GAIN&speed=S] or tracker:FILE, or training.teacher in the recipe")
    teacher = _resolve_spec(teacher, base) if not args.teacher else teacher
    print(f"teacher {teacher}")
    return _launch(DistillConfig, distill, recipe, training, "training", bool(args.resume), teacher=teacher,
                   run_dir=str(_run_dir(args, recipe)), **settings)
