"""The `--view` options `teleop serve` and `vla-serve` share: rerun's web viewer on loopback, a saved .rrd."""

from __future__ import annotations

import argparse
from pathlib import Path

from omniclone.commands._args import output_file, positive_float


def add_view_arguments(parser: argparse.ArgumentParser) -> None:
    from omniclone.viz.viewer import DEFAULT_GRPC_PORT, DEFAULT_WEB_PORT

    view = parser.add_argument_group("live view (rerun)")
    view.add_argument("--view", action="store_true",
                      help="serve rerun's web viewer on loopback and print its URL: the robot and the reference as 3-D body "
                           "poses, the latency stages and the tracking error, live")
    view.add_argument("--view-port", type=int, default=DEFAULT_WEB_PORT, metavar="PORT", help=f"web viewer HTTP port (default {DEFAULT_WEB_PORT})")
    view.add_argument("--view-grpc-port", type=int, default=DEFAULT_GRPC_PORT, metavar="PORT",
                      help=f"port the viewer's data is served on (default {DEFAULT_GRPC_PORT})")
    view.add_argument("--view-rate", type=positive_float, default=15.0, metavar="HZ", help="3-D poses per second in the view (default 15)")
    view.add_argument("--view-save", type=output_file, metavar="FILE.rrd",
                      help="also write the view to this file (open it later with `python -m rerun FILE.rrd`); works without --view")


def open_view(args: argparse.Namespace, application: str, loop_priority: int = 0):
    """The live view the options ask for, opened (its URL printed), or None; CommandError when it cannot be served.

    `loop_priority`: the loop's SCHED_FIFO priority (0: normal); the view's logging thread then runs two below it."""
    if not (args.view or args.view_save):
        return None
    from omniclone.commands import CommandError
    from omniclone.viz.live_view import LiveView, LiveViewConfig
    from omniclone.viz.viewer import ViewerError

    for name, port in (("--view-port", args.view_port), ("--view-grpc-port", args.view_grpc_port)):
        if not 1 <= port <= 65535:
            raise CommandError(f"{name} must be a port number 1..65535, got {port}")
    view = LiveView(LiveViewConfig(application=application, serve=args.view, web_port=args.view_port, grpc_port=args.view_grpc_port,
                                   save_path=Path(args.view_save) if args.view_save else None, pose_hz=args.view_rate,
                                   thread_priority=max(loop_priority - 2, 1) if loop_priority > 0 else 0))
    try:
        url = view.open()
    except ViewerError as exc:
        raise CommandError(str(exc)) from None
    if url:
        print(f"live view: {url}", flush=True)
    if args.view_save:
        print(f"live view saved to {args.view_save}", flush=True)
    return view


def close_view(view) -> None:
    """Close the live view (its last ticks logged, the viewer stopped) and say what it showed."""
    if view is None:
        return
    view.close()
    s = view.stats()
    print(f"live view: {s['logged_ticks']} ticks and {s['logged_poses']} 3-D poses logged, {s['dropped']} ticks dropped", flush=True)
