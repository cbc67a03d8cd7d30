"""Which low-level controller `omniclone_g1` runs: the one place that picks it from the config.

`controller="auto"` (the default) and `"tracker"` run OmniClone's transformer tracker: the policy
shipped with the package (`omniclone.controller.default_tracker()`), or `checkpoint`, an exported
tracker ONNX. `joint_replay` (the reference's joints as PD targets, no balance) and `hold` (PD to
the default pose) are the baselines.
"""

from __future__ import annotations

from omniclone.controller.base import Controller, HoldController, JointReplayController

CONTROLLER_CHOICES: tuple[str, ...] = ("auto", "tracker", "joint_replay", "hold")


def resolve_controller_name(name: str, checkpoint: str | None = None) -> str:
    if name not in CONTROLLER_CHOICES:
        raise ValueError(f"omniclone_g1: controller must be one of {CONTROLLER_CHOICES}, got {name!r}")
    return "tracker" if name == "auto" else name


def make_controller(name: str = "auto", checkpoint: str | None = None) -> tuple[str, Controller]:
    """(resolved name, controller) for `--robot.controller` / `--robot.checkpoint`."""
    resolved = resolve_controller_name(name, checkpoint)
    if checkpoint and resolved != "tracker":
        raise ValueError(f"omniclone_g1: checkpoint={checkpoint!r} needs controller=tracker (or auto), not {name!r}")
    if resolved == "tracker":
        from omniclone.controller.tracker import TrackerController, default_tracker

        return resolved, TrackerController(checkpoint) if checkpoint else default_tracker()
    if resolved == "hold":
        return resolved, HoldController()
    return resolved, JointReplayController()
