"""Choosing the controller a 50 Hz loop runs: a built-in name or any class implementing `Controller`."""

from __future__ import annotations

import ast
import importlib

from omniclone.controller.base import Controller

DEFAULT_CONTROLLER: str = "tracker"
# name -> "module:attribute" of the factory; `tracker` without options is the shipped default policy,
# `tracker` with `policy=PATH.onnx` another exported tracker.
BUILTIN: dict[str, tuple[str, ...]] = {
    "replay": ("omniclone.controller.base:JointReplayController",),
    "hold": ("omniclone.controller.base:HoldController",),
    "tracker": ("omniclone.controller.tracker:TrackerController",),
}
DEFAULT_TRACKER: str = "omniclone.controller.tracker:default_tracker"


def parse_options(pairs: list[str] | None) -> dict[str, object]:
    """["key=value", ...] -> kwargs; values that read as Python literals (numbers, True, None) become them."""
    out: dict[str, object] = {}
    for pair in pairs or []:
        key, sep, value = pair.partition("=")
        if not sep or not key.isidentifier():
            raise ValueError(f"controller option {pair!r}: expected KEY=VALUE")
        try:
            out[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            out[key] = value
    return out


def _resolve(target: str):
    module_name, _, attr = target.partition(":")
    module = importlib.import_module(module_name)
    return getattr(module, attr)


def make_controller(spec: str = DEFAULT_CONTROLLER, options: dict[str, object] | None = None) -> Controller:
    """`replay`, `hold`, `tracker`, or `package.module:Class`, constructed with `options` as keyword arguments."""
    options = options or {}
    candidates = BUILTIN.get(spec, (spec,) if ":" in spec else ())
    if spec == "tracker" and not options:
        candidates = (DEFAULT_TRACKER,)
    if not candidates:
        raise ValueError(f"controller {spec!r}: expected one of {sorted(BUILTIN)} or package.module:Class")
    errors = []
    factory = None
    for target in candidates:
        try:
            factory = _resolve(target)
            break
        except (ImportError, AttributeError) as exc:
            errors.append(f"{target}: {exc}")
    if factory is None:
        raise ValueError(f"controller {spec!r} cannot be loaded: " + "; ".join(errors))
    try:
        controller = factory(**options)
    except (TypeError, OSError) as exc:  # OSError: a policy file that is missing or unreadable
        raise ValueError(f"controller {spec!r}: {exc}") from None
    if not isinstance(controller, Controller):
        raise ValueError(f"controller {spec!r} does not implement omniclone.controller.Controller (horizon, reset, act)")
    return controller

