"""The one policy-spec grammar of every command that takes a controller.

    default                     OmniClone's shipped default tracker
    hold                        PD to the default pose (what doing nothing scores)
    replay                      the reference's joint angles as PD targets (no balance)
    tracker:FILE.onnx           an exported OmniClone tracker (teacher or student); a bare FILE.onnx too
    twist2:FILE.onnx[?OPTIONS]  TWIST2's general motion tracker; options drift=GAIN (1/s), lookahead=K, speed=S
    holosoma:FILE.onnx          holosoma's whole-body tracker (it plays the motion embedded in its graph)
    module:package.module:Class any class implementing `Controller` (options become keyword arguments);
                                a bare package.module:Class too
Options follow a `?` as key=value pairs joined by `&` (values that read as Python literals become them).
Each controller carries its actuation model (`controller.actuation`), from which the runtime sets up
its PD: see `omniclone.embodiment.actuation`.

Every command that drives a robot (`teleop serve --controller`, `omniclone_g1 --robot.controller`,
`vla-serve --controller`) picks its controller with `make_controller`: the grammar, the older names
(`ALIASES`: `auto`, `tracker` for the shipped tracker, `joint_replay`) and an exported tracker given
by its own flag (`--robot.checkpoint`, `--tracker-checkpoint`, teleop's `--controller-arg policy=FILE`).
"""

from __future__ import annotations

import ast
import importlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import parse_qsl

from omniclone.controller.base import Controller

KINDS: tuple[str, ...] = ("default", "hold", "replay", "tracker", "twist2", "holosoma", "module")
NEEDS_FILE = frozenset({"tracker", "twist2", "holosoma"})
OPTIONS: dict[str, frozenset[str] | None] = {"twist2": frozenset({"drift", "lookahead", "speed"}), "module": None}  # None: any
GRAMMAR = "default, hold, replay, tracker:FILE.onnx, twist2:FILE.onnx[?drift=G&speed=S], holosoma:FILE.onnx, module:package.module:Class"
DEFAULT_CONTROLLER: str = "default"
ALIASES: dict[str, str] = {"auto": "default", "tracker": "default", "joint_replay": "replay"}  # older names every command takes


class ControllerSpecError(ValueError):
    """A policy spec that does not parse, names a missing file or an unknown option."""


@dataclass(frozen=True)
class ControllerSpec:
    text: str
    kind: str
    path: str | None = None  # the file (tracker, twist2, holosoma) or package.module:Class (module)
    options: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        """Short and filesystem-safe: the kind, and the file's stem or the class name."""
        if self.kind == "module":
            base = "module-" + self.path.rpartition(":")[2]
        else:
            base = self.kind if not self.path else f"{self.kind}-{Path(self.path).stem}"
        base += "".join(f"-{k}{v}" for k, v in sorted(self.options.items()))
        return re.sub(r"[^A-Za-z0-9_.-]+", "_", base)


def _literal(value: str) -> object:
    try:
        return ast.literal_eval(value)
    except (ValueError, SyntaxError):
        return value


def parse_controller_spec(text: str, extra_kinds: tuple[str, ...] = ()) -> ControllerSpec:
    """A `ControllerSpec` from the grammar above (plus `extra_kinds` without a file, e.g. OmniBench's oracle)."""
    text = text.strip()
    body, _, query = text.partition("?")
    kind, sep, rest = body.partition(":")
    windows_drive = len(kind) == 1 and rest.startswith("\\")
    if sep and kind in KINDS and not windows_drive:
        path = rest or None
    elif not sep and kind in KINDS + tuple(extra_kinds):
        path = None
    elif Path(body).suffix == ".onnx":
        kind, path = "tracker", body
    elif sep and re.fullmatch(r"[A-Za-z_][\w.]*", kind) and rest.isidentifier():
        kind, path = "module", body
    else:
        raise ControllerSpecError(f"unknown policy spec {text!r}; use one of {', '.join(extra_kinds + (GRAMMAR,))}")
    try:
        options = {k: _literal(v) for k, v in parse_qsl(query, strict_parsing=True)} if query else {}
    except ValueError:
        raise ControllerSpecError(f"policy spec {text!r}: options after '?' must be key=value pairs joined by '&'") from None
    allowed = OPTIONS.get(kind, frozenset())
    if allowed is not None and set(options) - allowed:
        raise ControllerSpecError(f"policy spec {text!r}: unknown option(s) {sorted(set(options) - allowed)}; {kind} takes {sorted(allowed) or 'none'}")
    if kind in NEEDS_FILE:
        if not path:
            raise ControllerSpecError(f"policy spec {text!r}: {kind} needs a file, e.g. {kind}:path/to/policy.onnx")
        if not Path(path).is_file():
            raise ControllerSpecError(f"policy spec {text!r}: no such file {path}")
    elif kind == "module":
        if not path or ":" not in path:
            raise ControllerSpecError(f"policy spec {text!r}: module needs package.module:Class")
    elif path:
        raise ControllerSpecError(f"policy spec {text!r}: {kind} takes no file")
    return ControllerSpec(text, kind, path, options)


def build_controller(spec: ControllerSpec | str, options: dict | None = None) -> Controller:
    """The controller a spec names; `options` (keyword arguments) are merged over the spec's own."""
    spec = parse_controller_spec(spec) if isinstance(spec, str) else spec
    opts = {**spec.options, **(options or {})}
    if spec.kind == "default":
        from omniclone.controller.tracker import default_tracker

        if opts:
            raise ControllerSpecError(f"policy spec {spec.text!r}: default takes no options")
        return default_tracker()
    if spec.kind in ("hold", "replay"):
        from omniclone.controller.base import HoldController, JointReplayController

        if opts:
            raise ControllerSpecError(f"policy spec {spec.text!r}: {spec.kind} takes no options")
        return HoldController() if spec.kind == "hold" else JointReplayController()
    if spec.kind == "tracker":
        from omniclone.controller.tracker import TrackerController

        if Path(spec.path).suffix != ".onnx":
            raise ControllerSpecError(f"policy spec {spec.text!r}: a tracker runs as an exported .onnx (`omniclone bench run` exports .pt checkpoints)")
        return TrackerController(spec.path)
    if spec.kind == "twist2":
        from omniclone.controller.twist2 import Twist2Controller

        return Twist2Controller(spec.path, lookahead=int(opts.get("lookahead", 1)), drift_correction=float(opts.get("drift", 0.0)),
                                speed=float(opts.get("speed", 1.0)))
    if spec.kind == "holosoma":
        raise ControllerSpecError(f"policy spec {spec.text!r}: holosoma plays the motion embedded in its graph, so it cannot follow a live "
                                  "reference; it runs in OmniBench (`omniclone bench run --policy holosoma:FILE`)")
    return _module_controller(spec, opts)


def _module_controller(spec: ControllerSpec, options: dict) -> Controller:
    module_name, _, attr = spec.path.partition(":")
    try:
        factory = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as exc:
        raise ControllerSpecError(f"policy spec {spec.text!r} cannot be loaded: {exc}") from None
    try:
        controller = factory(**options)
    except TypeError as exc:
        raise ControllerSpecError(f"policy spec {spec.text!r}: {exc}") from None
    if not isinstance(controller, Controller):
        raise ControllerSpecError(f"policy spec {spec.text!r} does not implement omniclone.controller.Controller (horizon, reset, act)")
    return controller


def parse_options(pairs: list[str] | None) -> dict[str, object]:
    """["key=value", ...] (a repeatable command-line flag) -> keyword arguments; values that read as Python literals become them."""
    out: dict[str, object] = {}
    for pair in pairs or []:
        key, sep, value = pair.partition("=")
        if not sep or not key.isidentifier():
            raise ControllerSpecError(f"controller option {pair!r}: expected KEY=VALUE")
        out[key] = _literal(value)
    return out


def resolve_controller_spec(text: str, tracker_file: str | None = None, *, where: str = "", file_flag: str = "checkpoint") -> ControllerSpec:
    """The spec a command's controller flag names, with `ALIASES` and an exported tracker given by its own flag
    (`file_flag`); errors start with `where` (e.g. "omniclone_g1: robot.") and name the flag."""
    name = ALIASES.get(text.strip(), text.strip())
    if tracker_file:
        if name != "default":
            raise ControllerSpecError(f"{where}{file_flag}={tracker_file!r} needs controller=tracker (or auto), not {text!r}")
        if not Path(tracker_file).is_file():
            raise ControllerSpecError(f"{where}{file_flag}={tracker_file}: no such file (an exported tracker .onnx)")
        name = f"tracker:{tracker_file}"
    try:
        return parse_controller_spec(name)
    except ControllerSpecError as exc:
        raise ControllerSpecError(f"{where}controller: {exc}") from None


def make_controller(text: str = DEFAULT_CONTROLLER, tracker_file: str | None = None, options: dict | None = None, *,
                    where: str = "", file_flag: str = "checkpoint") -> tuple[str, Controller]:
    """(spec name, controller) for a command's controller flags (`resolve_controller_spec`), built with `options` as
    keyword arguments; ValueError (a `ControllerSpecError`) naming the spec when it cannot be built."""
    spec = resolve_controller_spec(text, tracker_file, where=where, file_flag=file_flag)
    try:
        return spec.name, build_controller(spec, options)
    except (ValueError, OSError) as exc:  # OSError: a policy file that is missing or unreadable
        raise ControllerSpecError(f"{where}controller={text!r}: {exc}") from None
