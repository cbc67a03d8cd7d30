"""`omniclone demo`: the main job — all of OmniClone on the simulated G1 in one run (see `omniclone.demo`)."""

from __future__ import annotations

import argparse

from omniclone.demo.config import ASSIMP_BVH_DIR, DEFAULT_BVH_NAME, STAGES, TASK, DemoConfig


def register(subparsers) -> None:
    d = DemoConfig()
    parser = subparsers.add_parser(
        "demo",
        help=f"run OmniClone end to end on the simulated G1: retarget, record {TASK} by teleoperation, post-train ACT and "
        "measure its task SR, OmniBench, report",
        description=(
            "The whole of OmniClone on the embedded default, the simulated G1, in one run (under 15 minutes on 2 cores): "
            "(1) retarget a human BVH to the G1; (2) record scripted " + TASK + " episodes as `omniclone task record` does: "
            "a scripted operator streams its plan over UDP through the teleop receiver into the omniclone_g1 sim robot "
            "(default tracker, task scene, head camera rendered) while LeRobot's record loop writes each episode with its "
            "success verdict; (3) post-train ACT from scratch on them (omniclone vla-train --recipe recipes/vla/" + TASK + "_act.yaml) "
            "and measure its task SR on unseen layouts (omniclone task eval: vla-serve's closed loop); (4) a mini OmniBench of "
            "the default tracker and the hold baseline; (5) a one-page report (Markdown and self-contained HTML): the task's SR "
            "table (scripted operator and ACT) with a recorded episode's head-camera video and a third-person render of its "
            "layout, the tracker following the retargeted clip, plots, the dataset summary and the latency figures."
        ),
        epilog=f"Stages: {', '.join(STAGES)}. Each stage's result is kept in OUT/stages/, so --skip reuses an earlier run's.",
    )
    parser.add_argument("--out", default=str(d.out), help=f"output folder (default {d.out})")
    parser.add_argument("--bvh", help=f"human motion capture to retarget (default: {ASSIMP_BVH_DIR / DEFAULT_BVH_NAME}, CMU, "
                        "from Debian's assimp-testmodels, which scripts/bootstrap.sh installs)")
    parser.add_argument("--episodes", type=int, default=d.episodes,
                        help=f"scripted {TASK} episodes to record, layout seeds 0.. (default {d.episodes}; about 25 s each here)")
    parser.add_argument("--act-steps", type=int, default=d.act_steps,
                        help=f"ACT training steps with recipes/vla/{TASK}_act.yaml, camera at its images.size (default {d.act_steps})")
    parser.add_argument("--act-batch-size", type=int, default=d.act_batch_size, help=f"ACT batch size (default {d.act_batch_size})")
    parser.add_argument("--eval-trials", type=int, default=d.eval_trials,
                        help=f"omniclone task eval {TASK} trials of the trained ACT, on layouts unseen in recording (default {d.eval_trials})")
    parser.add_argument("--eval-seconds", type=float, default=d.eval_seconds,
                        help=f"a trial's time limit, task eval --max-seconds (default {d.eval_seconds:g})")
    parser.add_argument("--rollout-seconds", type=float, default=None,
                        help="seconds of the report's video of the default tracker following the retargeted clip in physics "
                        "(default: the whole clip)")
    parser.add_argument("--serve-chunk", type=int, default=d.serve_chunk,
                        help=f"steps of each ACT chunk the evaluation serves, task eval --chunk (default {d.serve_chunk})")
    parser.add_argument("--serve-exec", type=int, default=d.serve_exec,
                        help=f"steps each chunk runs before the next takes over, task eval --exec (default {d.serve_exec})")
    parser.add_argument("--bench-clips-per-stratum", type=int, default=d.bench_clips_per_stratum,
                        help=f"OmniBench clips per stratum, 18 strata (default {d.bench_clips_per_stratum})")
    parser.add_argument("--skip", action="append", default=[], metavar="STAGE[,STAGE]",
                        help=f"skip stages ({', '.join(STAGES)}); repeatable or comma-separated")
    parser.set_defaults(handler=run)


def config_from_args(args: argparse.Namespace) -> DemoConfig:
    from pathlib import Path

    skip = frozenset(s.strip() for item in args.skip for s in item.split(",") if s.strip())
    return DemoConfig(out=Path(args.out), bvh=Path(args.bvh) if args.bvh else None, episodes=args.episodes,
                      act_steps=args.act_steps, act_batch_size=args.act_batch_size, eval_trials=args.eval_trials,
                      eval_seconds=args.eval_seconds, rollout_seconds=args.rollout_seconds, serve_chunk=args.serve_chunk,
                      serve_exec=args.serve_exec, bench_clips_per_stratum=args.bench_clips_per_stratum, skip=skip)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from omniclone.commands import CommandError
    from omniclone.demo.config import DemoInputError
    from omniclone.demo.pipeline import StageError, run_demo

    try:
        config = config_from_args(args)
        summary = run_demo(config)
    except (DemoInputError, StageError) as exc:
        raise CommandError(str(exc)) from exc
    print()
    print("summary: " + ", ".join(f"{stage} {t:.0f} s" for stage, t in summary["timings_s"].items()) + f"; total {summary['total_s']:.0f} s")
    for stage, status in summary["status"].items():
        if status != "ran":
            print(f"  {stage}: {status}")
    if summary.get("report"):
        print(f"report: {Path(summary['report']).resolve()}")
        print(f"        {Path(summary['report']).with_suffix('.html').resolve()}")
    return 0
