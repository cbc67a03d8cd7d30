"""The `omniclone` command: one sub-command per user job.

Each job lives in `omniclone/commands/<job>.py` with `register(subparsers)` and is found there by
name (alphabetical in --help); parsers import only argparse, so `omniclone --help` is instant and
heavy libraries load when a job runs.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

import omniclone.commands
from omniclone.commands import CommandError


def command_modules() -> list[str]:
    """The job modules under omniclone/commands (every module not starting with an underscore)."""
    return sorted(m.name for m in pkgutil.iter_modules(omniclone.commands.__path__) if not m.name.startswith("_"))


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
    for name in command_modules():
        importlib.import_module(f"omniclone.commands.{name}").register(subparsers)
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
    # Run the imported module's main, so `python -m omniclone.cli` catches the same CommandError the jobs raise.
    from omniclone.cli import main as _main

    sys.exit(_main())
