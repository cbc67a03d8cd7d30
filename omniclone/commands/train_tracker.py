"""`omniclone train-tracker`: train the tracker (MuJoCo C on the CPU: DAgger from a teacher, then PPO fine-tuning; mjlab + rsl_rl: PPO, DAgger)."""

from __future__ import annotations

import argparse

EPILOG = """\
examples:
  omniclone train-tracker --recipe recipes/tracker/cpu.yaml
      (the shipped default: DAgger from TWIST2 on 2 CPU cores, settings in the recipe's training: section;
       --resume outputs/tracker/cpu/<run> continues it)
  omniclone train-tracker --recipe recipes/tracker/cpu.yaml --stage finetune --init outputs/tracker/cpu/<run>
      (PPO fine-tuning of that distilled student with the task's rewards, settings in training.finetune)
  omniclone train-tracker --backend mujoco --recipe my_recipe.yaml --teacher twist2:twist2_1017_20k.onnx?drift=3
  omniclone train-tracker --recipe recipes/tracker/omniclone.yaml --stage teacher --num-envs 4096 --device cuda
  omniclone train-tracker --recipe recipes/tracker/omniclone.yaml --stage student \\
      --teacher outputs/tracker/omniclone_teacher/<run>/model_29999.pt --num-envs 4096 --device cuda
  omniclone train-tracker --recipe recipes/tracker/omniclone.yaml --stage teacher --device cuda --gpus 0,1,2,3
      (multi-GPU: mjlab's launcher starts one torchrunx worker per GPU; rsl_rl averages gradients)
  omniclone train-tracker --recipe my_clip.npz --num-envs 64 --iterations 300   (CPU, one clip)

A run directory holds model_<it>.pt checkpoints, teacher.onnx / student.onnx (exported at every
save, with metadata), progress.jsonl (one JSON record per iteration) and, on mjlab, tensorboard logs
(tensorboard --logdir outputs/tracker).

Back-ends: mujoco (the default on the CPU) runs batched MuJoCo C envs on threads, distils a student
from any teacher spec (twist2:FILE.onnx[?drift=GAIN&speed=S], tracker:FILE.onnx|.pt) and fine-tunes it by PPO
(--stage finetune); mjlab (MuJoCo Warp, the
default with --device cuda, one or many GPUs) runs PPO for the teacher and DAgger for the student.
"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "train-tracker",
        help="train the whole-body tracker: DAgger student on MuJoCo C (CPU), PPO teacher / DAgger student on mjlab (GPU)",
        description="Train the OmniClone tracker. The student sees what a real G1 measures and is distilled from a "
        "teacher by DAgger, on batched MuJoCo C (CPU) or mjlab (MuJoCo Warp, GPU); on mjlab the privileged teacher learns by PPO.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--recipe", required=True, metavar="YAML|MOTION", help="data recipe (recipes/tracker/*.yaml) or a single motion file")
    p.add_argument("--backend", choices=("mujoco", "mjlab"), help="mujoco: batched MuJoCo C on CPU threads (default on the CPU); "
                   "mjlab: MuJoCo Warp (default with --device cuda); a recipe's training.backend also chooses")
    p.add_argument("--stage", choices=("teacher", "student", "finetune"), help="teacher (PPO, mjlab), student (DAgger) or finetune "
                   "(PPO on a distilled student, mujoco); default: the recipe's, else teacher on mjlab, student on mujoco")
    p.add_argument("--init", metavar="RUN|CKPT", help="stage finetune: the distillation run (or its model_*.pt) to start from "
                   "(default: the recipe's training.finetune.init)")
    p.add_argument("--teacher", metavar="SPEC", help="stage student: on mjlab a teacher checkpoint model_*.pt; on mujoco a teacher spec "
                   "twist2:FILE.onnx[?drift=GAIN&speed=S] or tracker:FILE.onnx|.pt (default: the recipe's training.teacher)")
    p.add_argument("--num-envs", type=int, help="parallel environments (default: the recipe's, else 64 on mjlab / 128 on mujoco)")
    p.add_argument("--iterations", type=int, help="iterations (mjlab: 24 steps per env each, default 1000; mujoco: the recipe's steps_per_env)")
    p.add_argument("--threads", type=int, default=2, help="mujoco back-end: physics threads (default 2)")
    p.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    p.add_argument("--gpus", default="0", help="comma-separated GPU indices for --device cuda, or 'all' (several = multi-GPU)")
    p.add_argument("--architecture", choices=("transformer", "mlp"), default="transformer", help="policy network (mlp: the ablation)")
    p.add_argument("--teacher-architecture", choices=("transformer", "mlp"), default="transformer", help="network of the --teacher checkpoint")
    p.add_argument("--log-root", default="outputs/tracker", help="where runs are written (default outputs/tracker)")
    p.add_argument("--run-name", default="", help="suffix of the run directory")
    p.add_argument("--resume", metavar="RUN|CKPT", help="continue a run directory (latest checkpoint) or a given checkpoint")
    p.add_argument("--save-interval", type=int, help="iterations between checkpoints (default: the recipe's, else 100)")
    p.add_argument("--max-minutes", type=float, help="stop after this much wall time, saving a checkpoint (default: the recipe's, else no limit)")
    p.add_argument("--no-randomization", action="store_true", help="train without domain randomisation")
    p.add_argument("--seed", type=int, default=42)
    p.set_defaults(handler=_run)


def _recipe_training(path: str) -> dict:
    """The `training:` section of a recipe YAML ({} for a motion file or a recipe without one)."""
    from pathlib import Path

    if Path(path).suffix.lower() not in (".yaml", ".yml"):
        return {}
    from omniclone.commands import CommandError
    from omniclone.motion.recipe import RecipeError, load_recipe

    try:
        return dict(load_recipe(path).training)
    except RecipeError as exc:
        raise CommandError(str(exc)) from exc


def _gpus(text: str) -> tuple[int, ...] | str:
    if text == "all":
        return "all"
    try:
        return tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        from omniclone.commands import CommandError

        raise CommandError(f"--gpus {text!r}: expected comma-separated integers such as 0,1 or 'all'") from None


def _run(args) -> int:
    from pathlib import Path

    from omniclone.commands import CommandError

    if not Path(args.recipe).is_file():
        raise CommandError(f"--recipe {args.recipe}: no such file (a recipe .yaml or a motion .npz/.csv/.pkl)")
    training = _recipe_training(args.recipe)
    backend = args.backend or training.get("backend") or ("mjlab" if args.device == "cuda" else "mujoco")
    if backend == "mujoco":
        from omniclone.commands._train_mujoco import run_mujoco

        return run_mujoco(args, training)
    args.stage = args.stage or "teacher"
    args.num_envs = args.num_envs if args.num_envs is not None else 64
    args.iterations = args.iterations if args.iterations is not None else 1000
    args.save_interval = args.save_interval if args.save_interval is not None else 100
    args.max_minutes = args.max_minutes if args.max_minutes is not None else 0.0
    if args.stage == "student" and not args.teacher and not args.resume:
        raise CommandError("--stage student needs --teacher CKPT (a teacher model_*.pt)")
    if args.teacher and not Path(args.teacher).is_file():
        raise CommandError(f"--teacher {args.teacher}: no such checkpoint")
    if args.num_envs < 1 or args.iterations < 1:
        raise CommandError("--num-envs and --iterations must be >= 1")
    if args.device == "cuda":
        import torch

        if not torch.cuda.is_available():
            raise CommandError("--device cuda: no CUDA device is visible to torch")
    from omniclone.train.launch import TrainTrackerOptions, train_tracker

    gpus = _gpus(args.gpus)
    same_name = ("stage", "teacher", "teacher_architecture", "num_envs", "device", "iterations", "architecture", "log_root",
                 "run_name", "resume", "seed", "save_interval", "max_minutes")
    opts = TrainTrackerOptions(
        motion=args.recipe,
        gpus=gpus if isinstance(gpus, tuple) else (0,),
        randomize=not args.no_randomization,
        **{name: getattr(args, name) for name in same_name},
    )
    if gpus == "all":
        opts.gpus = ()
    try:
        run_dir = train_tracker(opts)
    except (FileNotFoundError, ValueError) as exc:
        raise CommandError(str(exc)) from exc
    print(f"run directory: {run_dir}")
    return 0
