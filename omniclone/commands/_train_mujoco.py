"""`omniclone train-tracker --backend mujoco`: DAgger distillation on batched MuJoCo C (the CPU back-end).

Settings come from the recipe's `training:` section (see recipes/tracker/cpu.yaml), overridden by
the command line. Generator suites the recipe names (`generate_suites`, OmniBench seeds other than
the evaluation's 0) are built first when they are missing.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

from omniclone.cli import CommandError

EVALUATION_SEED = 0  # OmniBench's evaluation suite; never trained on
_COMMAND_KEYS = {"backend", "stage", "generate_suites", "suite_root"}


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


def run_mujoco(args, training: dict) -> int:
    from omniclone.train.command import load_library
    from omniclone.train.distill import DistillConfig, distill, latest_checkpoint

    recipe = Path(args.recipe)
    base = recipe.resolve().parent
    stage = args.stage or training.get("stage", "student")
    if stage != "student":
        raise CommandError("--backend mujoco distils a student (--stage student) from a teacher; PPO for a privileged teacher runs on --backend mjlab")
    fields = {f.name for f in dataclasses.fields(DistillConfig)}
    unknown = sorted(set(training) - fields - _COMMAND_KEYS)
    if unknown:
        raise CommandError(f"{recipe}: training.{unknown[0]} is not a setting of the mujoco back-end (known: {sorted(fields - {'motion', 'teacher', 'run_dir'} | _COMMAND_KEYS)})")
    teacher = args.teacher or training.get("teacher")
    if not teacher:
        raise CommandError("--backend mujoco needs a teacher: --teacher twist2:FILE.onnx[?drift=GAIN] or tracker:FILE, or training.teacher in the recipe")
    teacher = _resolve_spec(teacher, base) if not args.teacher else teacher
    if args.resume:
        run_dir = Path(args.resume)
        if run_dir.is_file():
            run_dir = run_dir.parent
        if latest_checkpoint(run_dir) is None:
            raise CommandError(f"--resume {args.resume}: no model_*.pt checkpoint there")
    else:
        name = time.strftime("%Y-%m-%d_%H-%M-%S") + (f"_{args.run_name}" if args.run_name else "")
        run_dir = Path(args.log_root) / recipe.stem / name
    settings = {k: v for k, v in training.items() if k in fields - {"motion", "teacher", "run_dir"}}
    if "head_dims" in settings:
        settings["head_dims"] = tuple(settings["head_dims"])
    overrides = {"num_envs": args.num_envs, "iterations": args.iterations, "save_interval": args.save_interval, "max_minutes": args.max_minutes}
    settings.update({k: v for k, v in overrides.items() if v is not None})
    settings.update(threads=args.threads, seed=args.seed)
    if args.no_randomization:
        settings["randomize"] = False
    try:
        cfg = DistillConfig(motion=str(recipe), teacher=teacher, run_dir=str(run_dir), **settings)
    except TypeError as exc:
        raise CommandError(f"{recipe}: training settings: {exc}") from exc
    if cfg.num_envs < 1 or cfg.iterations < 1:
        raise CommandError("--num-envs and --iterations must be >= 1")
    if training.get("generate_suites"):
        root = Path(str(training.get("suite_root", "outputs/train_suites")))
        _generate_suites(list(training["generate_suites"]), root if root.is_absolute() else base / root)
    try:
        library = load_library(recipe)
        print(f"motion library: {len(library.clips)} clips, {sum(c.duration for c in library.clips) / 60:.1f} min; teacher {teacher}")
        path = distill(cfg, library.clips, library.weights, resume=bool(args.resume))
    except (FileNotFoundError, ValueError) as exc:
        raise CommandError(str(exc)) from exc
    print(f"run directory: {run_dir}\nstudent: {path}")
    return 0
