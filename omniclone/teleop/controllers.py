"""Choosing the controller `teleop serve` runs: a policy spec (`omniclone.controller.spec`) plus options.

`--controller` takes the grammar of every OmniClone command (`default`, `hold`, `replay`,
`tracker:FILE.onnx`, `twist2:FILE.onnx[?drift=G]`, `module:package.module:Class` or a bare
`package.module:Class`); `--controller-arg KEY=VALUE` adds keyword arguments. `tracker` alone is
the shipped default, and `tracker` with `policy=PATH.onnx` another exported tracker (the older form).
"""

from __future__ import annotations

import ast

from omniclone.controller.base import Controller
from omniclone.controller.spec import build_controller, parse_controller_spec

DEFAULT_CONTROLLER: str = "default"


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


def make_controller(spec: str = DEFAULT_CONTROLLER, options: dict[str, object] | None = None) -> Controller:
    """The controller a spec names, built with `options` as keyword arguments (ValueError when it cannot be)."""
    options = dict(options or {})
    if spec == "tracker":
        policy = options.pop("policy", None)
        spec = f"tracker:{policy}" if policy else "default"
    try:
        return build_controller(parse_controller_spec(spec), options)
    except (ValueError, OSError) as exc:  # OSError: a policy file that is missing or unreadable
        raise ValueError(f"controller {spec!r}: {exc}") from None
