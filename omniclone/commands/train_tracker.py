"""`omniclone train-tracker`: train the tracker on mjlab + rsl_rl (teacher PPO, then student DAgger)."""

from __future__ import annotations

import argparse

EPILOG = """\
examples:
  omniclone train-tracker --recipe recipes/tracker/omniclone.yaml --stage teacher --num-envs 4096 --device cuda
  omniclone train-tracker --recipe recipes/tracker/omniclone.yaml --stage student \\
      --teacher outputs/tracker/omniclone_teacher/<run>/model_29999.pt --num-envs 4096 --device cuda
  omniclone train-tracker --recipe recipes/tracker/omniclone.yaml --stage teacher --device cuda --gpus 0,1,2,3
      (multi-GPU: mjlab's launcher starts one torchrunx worker per GPU; rsl_rl averages gradients)
  omniclone train-tracker --recipe my_clip.npz --num-envs 64 --iterations 300   (CPU, one clip)

A run directory holds model_<it>.pt checkpoints, teacher.onnx / student.onnx (exported at every
save, with metadata), tensorboard logs (tensorboard --logdir outputs/tracker) and progress.jsonl.
"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "train-tracker",
        help="train the whole-body tracker: PPO teacher, DAgger student (mjlab + rsl_rl)",
        description="Train the OmniClone tracker in mjlab (MuJoCo Warp) with rsl_rl. The teacher sees privileged "
        "state and learns by PPO; the student sees what a real G1 measures and is distilled from a teacher by DAgger.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--recipe", required=True, metavar="YAML|MOTION", help="data recipe (recipes/tracker/*.yaml) or a single motion file")
    p.add_argument("--stage", choices=("teacher", "student"), default="teacher")
    p.add_argument("--teacher", metavar="CKPT", help="teacher checkpoint model_*.pt (stage student)")
    p.add_argument("--num-envs", type=int, default=64, help="parallel environments (default 64; thousands on a GPU)")
    p.add_argument("--iterations", type=int, default=1000, help="PPO / distillation iterations (24 steps per env each)")
    p.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    p.add_argument("--gpus", default="0", help="comma-separated GPU indices for --device cuda, or 'all' (several = multi-GPU)")
    p.add_argument("--architecture", choices=("transformer", "mlp"), default="transformer", help="policy network (mlp: the ablation)")
    p.add_argument("--teacher-architecture", choices=("transformer", "mlp"), default="transformer", help="network of the --teacher checkpoint")
    p.add_argument("--log-root", default="outputs/tracker", help="where runs are written (default outputs/tracker)")
    p.add_argument("--run-name", default="", help="suffix of the run directory")
    p.add_argument("--resume", metavar="RUN|CKPT", help="continue a run directory (latest checkpoint) or a given checkpoint")
    p.add_argument("--save-interval", type=int, default=100, help="iterations between checkpoints")
    p.add_argument("--max-minutes", type=float, default=0.0, help="stop after this much wall time, saving a checkpoint (0: no limit)")
    p.add_argument("--no-randomization", action="store_true", help="train without domain randomisation")
    p.add_argument("--seed", type=int, default=42)
    p.set_defaults(handler=_run)


def _gpus(text: str) -> tuple[int, ...] | str:
    if text == "all":
        return "all"
    try:
        return tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        from omniclone.cli import CommandError

        raise CommandError(f"--gpus {text!r}: expected comma-separated integers such as 0,1 or 'all'") from None


def _run(args) -> int:
    from pathlib import Path

    from omniclone.cli import CommandError

    if not Path(args.recipe).is_file():
        raise CommandError(f"--recipe {args.recipe}: no such file (a recipe .yaml or a motion .npz/.csv/.pkl)")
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
