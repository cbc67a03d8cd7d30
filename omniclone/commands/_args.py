"""Argument types the job parsers share: numbers that must be positive, paths whose folder must exist."""

from __future__ import annotations

import argparse
from pathlib import Path


def positive_float(text: str) -> float:
    """argparse type: a finite number above zero (a rate, a duration)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer above zero (a size, a count)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text}")
    return value


def output_file(text: str) -> str:
    """argparse type: a file to write, in a folder that already exists (nothing is created silently)."""
    parent = Path(text).expanduser().parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: folder {parent} does not exist")
    if Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a folder, expected a file name")
    return text


def add_scene_arguments(parser) -> None:
    """--scene / --scene-seed of the sim back-end (`embodiment.task_layout`), shared by every job that drives the sim G1."""
    from omniclone.embodiment.task_layout import EMPTY_SCENE, SCENE_NAMES

    parser.add_argument("--scene", default=EMPTY_SCENE, choices=SCENE_NAMES,
                        help="sim scene: empty (default, the floor), pick_place (a table, a cube and a target zone; hands with fingers) "
                             "or squat_pick_place (the cube on a low shelf); ignored by --robot unitree")
    parser.add_argument("--scene-seed", type=int, default=0, metavar="N", help="seed of the task scene's cube and target layout (default 0)")
