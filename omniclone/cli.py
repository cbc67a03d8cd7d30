"""The `omniclone` command: one sub-command per user job.

Each job lives in `omniclone/commands/<job>.py` with `register(subparsers)`; parsers import only
argparse, so `omniclone --help` is instant and heavy libraries load when a job runs.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# (module under omniclone.commands, in the order --help lists them)
COMMAND_MODULES: tuple[str, ...] = ("demo", "motion", "data", "train-tracker")


class CommandError(Exception):
    """A user-facing failure: printed as one line, exit status 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="omniclone",
        description=(
            "Whole-body teleoperation, demonstration collection and VLA post-training for the Unitree G1. "
            "Every job runs on the simulated G1 by default."
        ),
    )
    parser.add_argument("--version", action="version", version=f"omniclone {_version()}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for name in COMMAND_MODULES:
        importlib.import_module(f"omniclone.commands.{name.replace('-', '_')}").register(subparsers)
    return parser


def _version() -> str:
    from omniclone import __version__

    return __version__


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 0 if args.command is None else 2
    try:
        result = args.handler(args)
    except CommandError as exc:
        print(f"omniclone {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
