"""`omniclone motion info|convert|render`: inspect, convert and render G1 motion files."""

from __future__ import annotations

import argparse
import json

from omniclone.commands._args import output_file, positive_float, positive_int


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "motion",
        help="inspect, convert and render G1 motion files (LAFAN1 CSV, mjlab npz, GMR pkl, OmniClone npz)",
        description="Inspect, convert and render G1 motion files. Formats are detected from the file.",
    )
    sub = parser.add_subparsers(dest="motion_command", metavar="ACTION", title="actions")
    parser.set_defaults(handler=lambda args: parser.print_help() or 2)

    info = sub.add_parser("info", help="duration, fps, root speed and height statistics, joint-limit violations")
    info.add_argument("file", help="motion file (.csv LAFAN1-G1, .npz mjlab or OmniClone, .pkl GMR)")
    info.add_argument("--format", choices=_formats(), help="override the detected format")
    info.add_argument("--source-fps", type=positive_float, help="frame rate of formats that store none (LAFAN1 CSV: 30)")
    info.add_argument("--json", action="store_true", help="print the statistics as JSON")
    info.set_defaults(handler=_info)

    convert = sub.add_parser(
        "convert",
        help="convert between formats, optionally resampling",
        description="Convert a motion file. The output format follows the name: .csv LAFAN1-G1, .pkl GMR, "
        "*.mjlab.npz mjlab/BeyondMimic (trains in mjlab's tracking task), other .npz OmniClone.",
    )
    convert.add_argument("input")
    convert.add_argument("output", type=output_file)
    convert.add_argument("--fps", type=positive_float, help="resample to this rate (e.g. 50 for training)")
    convert.add_argument("--format", choices=_formats(), help="output format (default: from the output name)")
    convert.add_argument("--input-format", choices=_formats(), help="override the detected input format")
    convert.add_argument("--source-fps", type=positive_float, help="frame rate of inputs that store none (LAFAN1 CSV: 30)")
    convert.add_argument(
        "--on-limit", choices=("report", "clamp", "error"), default="report",
        help="joint values outside the G1's limits: report them (default), clamp them, or refuse the file",
    )
    convert.set_defaults(handler=_convert)

    render = sub.add_parser("render", help="play a clip kinematically in MuJoCo and write an mp4")
    render.add_argument("file")
    render.add_argument("output", type=output_file, help="output .mp4")
    render.add_argument("--fps", type=positive_float, default=30.0, help="video frame rate (default 30)")
    render.add_argument("--camera", default="tracking", help="camera: tracking (chase camera, default) or head_camera")
    render.add_argument("--width", type=positive_int, default=640)
    render.add_argument("--height", type=positive_int, default=480)
    render.add_argument("--start", type=float, default=0.0, help="first second to render")
    render.add_argument("--duration", type=positive_float, help="seconds to render (default: to the end)")
    render.add_argument("--source-fps", type=positive_float, help="frame rate of inputs that store none (LAFAN1 CSV: 30)")
    render.set_defaults(handler=_render)


def _formats() -> tuple[str, ...]:
    return ("lafan_csv", "mjlab_npz", "gmr_pkl", "omniclone_npz")


def _load(path: str, fmt: str | None = None, source_fps: float | None = None, on_limit: str = "report"):
    from omniclone.commands import CommandError
    from omniclone.motion import MotionFormatError, load_motion

    try:
        return load_motion(path, format=fmt, source_fps=source_fps, on_limit=on_limit)
    except (MotionFormatError, ValueError, OSError) as exc:
        raise CommandError(str(exc)) from exc


def _info(args: argparse.Namespace) -> int:
    from omniclone.motion import format_stats, motion_stats

    clip = _load(args.file, args.format, args.source_fps)
    stats = motion_stats(clip)
    if args.json:
        print(json.dumps(stats.as_dict(), indent=2))
    else:
        print(format_stats(stats))
    return 0


def _convert(args: argparse.Namespace) -> int:
    from omniclone.commands import CommandError
    from omniclone.motion import save_motion

    clip = _load(args.input, args.input_format, args.source_fps, args.on_limit)
    if args.fps is not None:
        clip = clip.resample(args.fps)
    try:
        path = save_motion(clip, args.output, format=args.format)
    except (ValueError, OSError) as exc:
        raise CommandError(str(exc)) from exc
    print(f"wrote {path}: {clip.num_frames} frames at {clip.fps:g} fps ({clip.duration:.2f} s)")
    return 0


def _render(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from omniclone.commands import CommandError
    from omniclone.sim.playback import render_clip

    clip = _load(args.file, None, args.source_fps)
    end = clip.duration if args.duration is None else min(clip.duration, args.start + args.duration)
    if not 0.0 <= args.start < end:
        raise CommandError(f"--start {args.start} is outside the clip (0 to {clip.duration:.2f} s)")
    clip = clip.time_slice(args.start, end)
    bar = tqdm(total=int(clip.duration * args.fps) + 1, unit="frame", desc="render")

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    try:
        summary = render_clip(clip, args.output, fps=args.fps, camera=args.camera, width=args.width, height=args.height, progress=progress)
    except ValueError as exc:
        raise CommandError(str(exc)) from exc
    finally:
        bar.close()
    print(f"wrote {summary.path}: {summary.frames} frames, {summary.width}x{summary.height} at {summary.fps:g} fps, camera {summary.camera}")
    return 0
