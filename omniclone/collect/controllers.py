"""Which low-level controller `omniclone_g1` runs: the one place that picks it from the config.

`--robot.controller` takes the policy-spec grammar of every OmniClone command
(`omniclone.controller.spec`): `default` (OmniClone's shipped tracker), `hold`, `replay`,
`tracker:FILE.onnx`, `twist2:FILE.onnx[?drift=G]`, `module:package.module:Class`. The older names
stay as aliases: `auto` and `tracker` (the shipped tracker, or `--robot.checkpoint`), `joint_replay`.
"""

from __future__ import annotations

from omniclone.controller.base import Controller
from omniclone.controller.spec import ControllerSpec, build_controller, parse_controller_spec

ALIASES: dict[str, str] = {"auto": "default", "joint_replay": "replay"}


def resolve_controller_spec(name: str, checkpoint: str | None = None) -> ControllerSpec:
    """The spec `--robot.controller` (and `--robot.checkpoint`, an exported tracker) name; ValueError when they do not parse."""
    text = ALIASES.get(name, name)
    if checkpoint:
        if text not in ("default", "tracker"):
            raise ValueError(f"omniclone_g1: checkpoint={checkpoint!r} needs controller=tracker (or auto), not {name!r}")
        from pathlib import Path

        if not Path(checkpoint).is_file():
            raise ValueError(f"omniclone_g1: robot.checkpoint={checkpoint}: no such file (an exported tracker .onnx)")
        text = f"tracker:{checkpoint}"
    elif text == "tracker":
        text = "default"
    try:
        return parse_controller_spec(text)
    except ValueError as exc:
        raise ValueError(f"omniclone_g1: robot.controller: {exc}") from None


def make_controller(name: str = "auto", checkpoint: str | None = None) -> tuple[str, Controller]:
    """(spec name, controller) for `--robot.controller` / `--robot.checkpoint`."""
    spec = resolve_controller_spec(name, checkpoint)
    return spec.name, build_controller(spec)
