"""`omniclone task`: pick-and-place in the simulated task scenes — scripted demonstrations (`record`) and a VLA policy's
success rate (`eval`) (see `omniclone.tasks`)."""

from __future__ import annotations

import argparse

from omniclone.embodiment.task_layout import TASK_NAMES


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "task",
        help="pick-and-place task scenes in sim: record scripted teleoperated demonstrations, evaluate a VLA policy's success rate",
        description="Jobs on the simulated task scenes (a table, a cube and a target zone; the G1's hands with fingers).",
    )
    jobs = parser.add_subparsers(dest="task_job", metavar="JOB", required=True)
    record = jobs.add_parser(
        "record",
        help="record scripted demonstrations through the real teleop path",
        description=(
            "A scripted operator plans each episode from the cube and target it sees (reach, pre-grasp, close the hand, "
            "lift, carry, place, release, retract; a squat for squat_pick_place), realises it on the G1 with OmniBench's "
            "whole-body IK while watching the robot's hand, and streams it over UDP through the teleop receiver and FIFO "
            "into the omniclone_g1 sim robot (the default tracker), while LeRobot's record loop writes the episodes. "
            "Every episode draws a new layout (seed + episode number); its row in meta/episodes holds the task's "
            "success flag and failure reason."
        ),
    )
    record.add_argument("task", choices=TASK_NAMES, help="the task scene")
    record.add_argument("--episodes", type=int, default=20, metavar="N", help="episodes to record (default 20)")
    record.add_argument("--root", required=True, metavar="DIR", help="dataset folder to create (must not exist)")
    record.add_argument("--seed", type=int, default=0, metavar="N", help="layout seed of the first episode (default 0)")
    record.add_argument("--controller", default="default", metavar="SPEC",
                        help="the robot's low-level controller, a policy spec (default: the shipped tracker)")
    record.add_argument("--camera", default="render", choices=("render", "synthetic", "none"),
                        help="head camera: render (default, 480x640 at 30 Hz), synthetic or none")
    record.add_argument("--repo-id", default="omniclone/task", help="the dataset's repo id (default omniclone/task)")
    record.set_defaults(handler=_record)
    ev = jobs.add_parser(
        "eval",
        help="success rate of a VLA policy served through vla-serve's loop",
        description=(
            "Each trial draws a layout (--seed + trial number), stands the G1 in front of it and serves the policy as "
            "`omniclone vla-serve` does (chunk executor with receding horizon, FK bridge, the tracker at 50 Hz in real "
            "time) until the task's success rule has held for --hold seconds or --max-seconds pass. Prints the paper's "
            "table (trials, SR), the time to success and the failure reasons; --out writes the figures as JSON."
        ),
    )
    ev.add_argument("task", choices=TASK_NAMES, help="the task scene")
    ev.add_argument("--policy", required=True, metavar="PATH|zmq://HOST:PORT", help="LeRobot checkpoint directory (.../pretrained_model) or a GR00T server")
    ev.add_argument("--trials", type=int, default=20, metavar="N", help="trials (default 20)")
    ev.add_argument("--seed", type=int, default=1000, metavar="N", help="layout seed of the first trial (default 1000: apart from task record's)")
    ev.add_argument("--chunk", type=int, default=16, metavar="N", help="steps of each chunk to use (default 16)")
    ev.add_argument("--exec", dest="exec_steps", type=int, default=8, metavar="E", help="steps each chunk runs (default 8)")
    ev.add_argument("--max-seconds", type=float, default=30.0, metavar="S", help="a trial's time limit (default 30)")
    ev.add_argument("--hold", type=float, default=1.0, metavar="S", help="seconds the success rule must hold to end a trial early (default 1)")
    ev.add_argument("--controller", default="default", metavar="SPEC", help="the low-level controller, a policy spec (default: the shipped tracker)")
    ev.add_argument("--inference", default="process", choices=("process", "thread"), help="where a LeRobot checkpoint runs (default process)")
    ev.add_argument("--out", metavar="FILE", help="write the summary as JSON here")
    ev.set_defaults(handler=_eval)


def _record(args: argparse.Namespace) -> int:
    from pathlib import Path

    from omniclone.commands import CommandError
    from omniclone.collect.errors import RecordingError
    from omniclone.tasks.record import RecordSettings, TaskRecordError, record_task

    if args.episodes < 1:
        raise CommandError(f"--episodes must be at least 1, got {args.episodes}")

    def progress(done: int, total: int, fields: dict) -> None:
        verdict = "success" if fields["task_success"] else f"failure ({fields['task_failure']})"
        print(f"episode {done}/{total} (layout seed {fields['task_seed']}): {verdict}", flush=True)

    settings = RecordSettings(task=args.task, root=Path(args.root), episodes=args.episodes, seed=args.seed,
                              controller=args.controller, camera=args.camera, repo_id=args.repo_id)
    try:
        summary = record_task(settings, progress)
    except (TaskRecordError, RecordingError, ValueError) as exc:
        raise CommandError(str(exc)) from None
    print(f"{summary['task']}: {summary['successes']}/{summary['episodes']} episodes succeeded "
          f"({100 * summary['success_rate']:.0f} %), {summary['frames']} frames in {summary['wall_s']:.0f} s -> {summary['root']}")
    for seed, reason in summary["failures"].items():
        print(f"  seed {seed}: {reason}")
    return 0


def _eval(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from omniclone.commands import CommandError
    from omniclone.tasks.evaluate import EvalSettings, TaskEvalError, evaluate_policy
    from omniclone.vla.policy import PolicyError

    def progress(done: int, total: int, trial) -> None:
        verdict = f"success in {trial.time_to_success_s:.1f} s" if trial.success else f"failure ({trial.failure})"
        print(f"trial {done}/{total} (layout seed {trial.seed}): {verdict}", flush=True)

    settings = EvalSettings(task=args.task, policy=args.policy, trials=args.trials, seed=args.seed, chunk=args.chunk,
                            exec_steps=args.exec_steps, max_seconds=args.max_seconds, hold_s=args.hold,
                            controller=args.controller, inference=args.inference)
    try:
        summary = evaluate_policy(settings, progress)
    except (TaskEvalError, PolicyError, ValueError) as exc:
        raise CommandError(str(exc)) from None
    print()
    print("| Task | Trials | SR |")
    print("|---|---:|---:|")
    print(f"| {summary['task']} | {summary['trials']} | {100 * summary['success_rate']:.2f} % |")
    if summary["time_to_success_s_median"] is not None:
        print(f"median time to success: {summary['time_to_success_s_median']:.1f} s")
    for reason, n in sorted(summary["failure_reasons"].items(), key=lambda kv: -kv[1]):
        print(f"  {n} of {summary['trials']} trials: {reason}")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(summary, indent=2))
    return 0
