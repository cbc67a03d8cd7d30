"""Which low-level controller `omniclone_g1` runs: the one place that picks it from the config.

`controller="auto"` (the default) resolves to the transformer tracker shipped with OmniClone
(`omniclone.controller.default_tracker()`) when that runtime is part of the installed package, and
to `JointReplayController` (the reference's joints as PD targets, no balance) otherwise.
`checkpoint` selects another tracker policy file.

MERGE POINT (lead): the tracker runtime lands as `omniclone.controller.TrackerController` with a
`default_tracker(path=None)` loader. `_tracker()` below is the only code that touches it; adjust its
two calls there if the final API differs.
"""

from __future__ import annotations

from omniclone.controller.base import Controller, HoldController, JointReplayController

CONTROLLER_CHOICES: tuple[str, ...] = ("auto", "tracker", "joint_replay", "hold")


class ControllerUnavailable(RuntimeError):
    pass


def tracker_available() -> bool:
    try:
        from omniclone.controller import default_tracker  # noqa: F401
    except ImportError:
        return False
    return True


def _tracker(checkpoint: str | None) -> Controller:
    try:
        from omniclone.controller import default_tracker
    except ImportError as exc:
        raise ControllerUnavailable(
            "omniclone_g1: the tracker runtime (omniclone.controller.default_tracker) is not part of this "
            "installation; use --robot.controller=joint_replay or hold"
        ) from exc
    return default_tracker(checkpoint) if checkpoint else default_tracker()


def resolve_controller_name(name: str, checkpoint: str | None = None) -> str:
    if name not in CONTROLLER_CHOICES:
        raise ValueError(f"omniclone_g1: controller must be one of {CONTROLLER_CHOICES}, got {name!r}")
    if name == "auto":
        return "tracker" if (checkpoint or tracker_available()) else "joint_replay"
    return name


def make_controller(name: str = "auto", checkpoint: str | None = None) -> tuple[str, Controller]:
    """(resolved name, controller) for `--robot.controller` / `--robot.checkpoint`."""
    resolved = resolve_controller_name(name, checkpoint)
    if checkpoint and resolved != "tracker":
        raise ValueError(f"omniclone_g1: checkpoint={checkpoint!r} needs controller=tracker (or auto), not {name!r}")
    if resolved == "tracker":
        return resolved, _tracker(checkpoint)
    if resolved == "hold":
        return resolved, HoldController()
    return resolved, JointReplayController()
