"""`omniclone dataset validate|upload|replay|export`: check a recorded LeRobot dataset offline, ship it to the Hub, replay an
episode in sim, or export it in the layout Isaac-GR00T trains on."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

GR00T_CONFIG_FILE = "omniclone_g1_config.py"  # written beside an Isaac-GR00T export


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "dataset",
        help="upload a recorded dataset to the Hugging Face Hub, replay an episode in simulation, or export it for Isaac-GR00T",
        description="Work with LeRobot datasets recorded by `lerobot-record --robot.type=omniclone_g1`.",
    )
    jobs = parser.add_subparsers(dest="dataset_command", metavar="JOB", title="jobs")

    va = jobs.add_parser(
        "validate",
        help="check a dataset offline and say what is wrong",
        description=(
            "Check every file of a recorded dataset offline (metadata, episode index, parquet rows and timestamps, "
            "video frame counts, meta/modality.json), as `upload` does before sending. A missing meta/modality.json "
            "of an omniclone_g1 dataset (lerobot-edit-dataset writes none) is regenerated from meta/info.json "
            "unless --no-repair."
        ),
    )
    va.add_argument("root", metavar="DIR", help="dataset folder")
    va.add_argument("--no-repair", action="store_true", help="only report; do not regenerate meta/modality.json")
    va.set_defaults(handler=run_validate)

    up = jobs.add_parser(
        "upload",
        help="validate a dataset and push it to the Hub",
        description=(
            "Validate every file of a recorded dataset (metadata, episode index, parquet rows and timestamps, video "
            "frame counts, meta/modality.json, regenerated from meta/info.json when missing) and push exactly the "
            "dataset's files to the Hub with your token "
            "(`huggingface-cli login`, $HF_TOKEN or --token). --dry-run validates and prints what would be sent."
        ),
    )
    up.add_argument("root", metavar="DIR", help="dataset folder (the --dataset.root of lerobot-record)")
    up.add_argument("--repo-id", required=True, help="Hub repository, USER/NAME")
    up.add_argument("--dry-run", action="store_true", help="validate and list the files; send nothing")
    up.add_argument("--private", action="store_true", help="create the repository as private")
    up.add_argument("--token", help="Hugging Face token (default: the logged-in one or $HF_TOKEN)")
    up.add_argument("--tag", action="append", default=[], help="extra dataset-card tag (repeatable)")
    up.set_defaults(handler=run_upload)

    rp = jobs.add_parser(
        "replay",
        help="replay an episode's command stream through the tracker in G1Sim and report tracking error",
        description=(
            "Replay the recorded command stream (action column) of one episode through the controller in the "
            "simulated G1, from the episode's first recorded state, and report the error against the recorded "
            "proprioception (observation.state)."
        ),
    )
    rp.add_argument("root", metavar="DIR", help="dataset folder")
    rp.add_argument("--episode", type=int, required=True, help="episode index")
    rp.add_argument("--controller", default="auto", help="auto (= tracker, the shipped policy or --checkpoint) | tracker | joint_replay | hold")
    rp.add_argument("--checkpoint", help="tracker policy file instead of the shipped one")
    rp.add_argument("--video", help="also write the replay, seen by the tracking camera, to this mp4")
    rp.add_argument("--json", help="write the report as JSON here")
    rp.set_defaults(handler=run_replay)

    ex = jobs.add_parser(
        "export",
        help="write a recorded dataset in the LeRobot v2.1 layout Isaac-GR00T post-trains on",
        description=(
            "Write a copy of a recorded (LeRobot v3.0) dataset in the layout Isaac-GR00T's LeRobotEpisodeLoader reads: "
            "LeRobot v2.1, one parquet and one mp4 per episode (data/chunk-CCC/episode_EEEEEE.parquet, "
            "videos/chunk-CCC/KEY/episode_EEEEEE.mp4), meta/info.json, episodes.jsonl, tasks.jsonl, "
            "episodes_stats.jsonl, and the recording's meta/modality.json and meta/stats.json; beside them "
            f"{GR00T_CONFIG_FILE}, the file Isaac-GR00T's launch_finetune.py takes as --modality-config-path. The "
            "recording is not changed; videos are hard-linked (or copied), never re-encoded."
        ),
    )
    ex.add_argument("--format", required=True, choices=("groot",), help="groot: Isaac-GR00T's LeRobot v2.1 layout")
    ex.add_argument("root", metavar="DATASET", help="dataset folder (the --dataset.root of lerobot-record)")
    ex.add_argument("out", metavar="OUT", help="new folder to write (must not exist)")
    ex.add_argument("--chunk", type=int, default=16, metavar="N", help=f"action chunk length (steps) in {GR00T_CONFIG_FILE} (default 16)")
    ex.set_defaults(handler=run_export)
    parser.set_defaults(handler=lambda args: parser.print_help() or 2)


def _require_dataset(root: Path) -> None:
    from omniclone.commands import CommandError

    if not (root / "meta" / "info.json").is_file():
        raise CommandError(f"{root}: not a LeRobot dataset ({'no meta/info.json' if root.is_dir() else 'no such directory'})")


def _validated(root: Path, *, repair: bool, purpose: str):
    """The dataset's report, its repairs printed; a CommandError listing the problems when there are any."""
    from omniclone.commands import CommandError
    from omniclone.collect.validate import validate_dataset

    _require_dataset(root)
    report = validate_dataset(root, repair=repair)
    for line in report.repaired:
        print(f"{root}: repaired {line}")
    if not report.ok:
        for line in report.errors[:20]:
            print(f"  {line}", file=sys.stderr)
        if len(report.errors) > 20:
            print(f"  ... and {len(report.errors) - 20} more", file=sys.stderr)
        raise CommandError(f"{root} is not {purpose}: {len(report.errors)} problem(s), listed above")
    return report


def run_validate(args: argparse.Namespace) -> int:
    root = Path(args.root)
    report = _validated(root, repair=not args.no_repair, purpose="a valid dataset")
    print(f"{root}: valid; {report.episodes} episode(s), {report.frames} frames at {report.fps:g} fps, robot {report.robot_type}, "
          f"{len(report.files)} files ({report.total_bytes / 2**20:.1f} MB)")
    if report.ignored:
        print(f"not part of the dataset: {len(report.ignored)} file(s), e.g. {', '.join(report.ignored[:3])}")
    return 0


def run_upload(args: argparse.Namespace) -> int:
    from omniclone.commands import CommandError

    root = Path(args.root)
    if "/" not in args.repo_id or args.repo_id.count("/") != 1 or not all(args.repo_id.split("/")):
        raise CommandError(f"--repo-id must be USER/NAME, got {args.repo_id!r}")
    report = _validated(root, repair=True, purpose="ready to upload")
    size_mb = report.total_bytes / 2**20
    print(f"{root}: {report.episodes} episode(s), {report.frames} frames at {report.fps:g} fps, robot {report.robot_type}")
    print(f"would send {len(report.files)} files ({size_mb:.1f} MB) to https://huggingface.co/datasets/{args.repo_id}")
    for rel in report.files:
        print(f"  {rel}")
    if report.ignored:
        print(f"left out {len(report.ignored)} file(s) that are not part of the dataset: {', '.join(report.ignored[:5])}"
              + (" ..." if len(report.ignored) > 5 else ""))
    if args.dry_run:
        print("dry run: valid, nothing sent")
        return 0
    if os.environ.get("HF_HUB_OFFLINE", "").lower() in {"1", "true", "yes", "on"}:
        raise CommandError("HF_HUB_OFFLINE is set: cannot reach the Hub (unset it, or use --dry-run)")
    if args.token:
        os.environ["HF_TOKEN"] = args.token
    from huggingface_hub import HfApi
    from huggingface_hub.errors import HfHubHTTPError, LocalTokenNotFoundError

    try:
        user = HfApi().whoami()
    except (LocalTokenNotFoundError, HfHubHTTPError, OSError) as exc:
        raise CommandError(f"no usable Hugging Face token ({exc}); run `huggingface-cli login` or pass --token") from exc
    from lerobot.datasets import LeRobotDataset

    dataset = LeRobotDataset(args.repo_id, root=root)
    dataset.push_to_hub(allow_patterns=report.files, private=args.private, tags=["omniclone", *args.tag])
    print(f"uploaded as {user.get('name', '?')} to https://huggingface.co/datasets/{args.repo_id}")
    return 0


def run_replay(args: argparse.Namespace) -> int:
    from omniclone.commands import CommandError

    _require_dataset(Path(args.root))  # before the heavy imports; LeRobot would look for it on the Hub
    from tqdm import tqdm

    from omniclone.collect.replay import ReplayError, replay_episode

    bar = tqdm(unit="tick", leave=False)

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    try:
        report = replay_episode(args.root, args.episode, controller=args.controller, checkpoint=args.checkpoint,
                                video=args.video, progress=progress)
    except (ReplayError, ValueError, FileNotFoundError) as exc:
        raise CommandError(str(exc)) from exc
    finally:
        bar.close()
    r = report
    fell = "did not fall" if r.replay_fell_at_s is None else f"fell at {r.replay_fell_at_s:.2f} s"
    print(f"episode {r.episode}: {r.frames} frames ({r.frames / r.recorded_frames_per_s:.2f} s), controller {r.controller}, replay {fell}")
    print(f"best-fitting lag: {r.lag_ticks} tick(s) ({r.lag_ticks * 1000 / r.recorded_frames_per_s:.0f} ms)")
    print(f"joint position RMSE {r.joint_rmse_deg:.2f} deg (max {r.joint_max_deg:.1f} deg; {r.joint_rmse_deg_no_lag:.2f} deg without lag)")
    print(f"waist orientation error {r.waist_orientation_mean_deg:.2f} deg mean; head RMSE {r.head_rmse_deg:.2f} deg; hand RMSE {r.hand_rmse:.3f}")
    if args.video:
        print(f"video: {args.video}")
    if args.json:
        Path(args.json).write_text(json.dumps(r.as_dict(), indent=2))
    return 0


def run_export(args: argparse.Namespace) -> int:
    from omniclone.commands import CommandError
    from omniclone.collect.groot_export import ExportError, export_groot
    from omniclone.vla.groot_protocol import isaac_gr00t_config_source

    if args.chunk < 1:
        raise CommandError(f"--chunk must be at least 1, got {args.chunk}")
    try:
        report = export_groot(args.root, args.out, extra_files={GR00T_CONFIG_FILE: isaac_gr00t_config_source(args.chunk)})
    except ExportError as exc:
        raise CommandError(str(exc)) from None
    out = Path(args.out)
    print(f"{out}: {report.episodes} episode(s), {report.frames} frames in Isaac-GR00T's LeRobot v2.1 layout "
          f"({len(report.files)} files; {report.linked_videos} video(s) hard-linked)")
    print(f"post-train with Isaac-GR00T: python gr00t/experiment/launch_finetune.py --dataset-path {out.resolve()} "
          f"--modality-config-path {(out / GR00T_CONFIG_FILE).resolve()} --embodiment-tag NEW_EMBODIMENT ...")
    return 0
