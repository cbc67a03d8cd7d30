"""Policy specs for `omniclone bench run --policy SPEC`: what to build for each, in each worker process.

    oracle              kinematic replay of the reference (MPJPE 0, SR 100: a check of the metric code)
    hold                PD to the default pose (what doing nothing scores)
    replay              the reference's joint angles as PD targets (no balance)
    twist2:PATH.onnx    TWIST2's general motion tracker in its own scene (1 kHz physics, its gains)
    holosoma:PATH.onnx  holosoma's whole-body tracker (its own embedded motion; explicit PD, foot friction 1.0)
    default             OmniClone's shipped default tracker (omniclone.controller.default_tracker)
    tracker:PATH        an OmniClone tracker: an exported .onnx (run directly) or an rsl_rl .pt checkpoint
                        (`omniclone bench run` exports it to ONNX first)
    PATH.onnx / PATH.pt the same, when the file carries OmniClone metadata
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from omniclone.bench.errors import PolicySpecError
from omniclone.controller.base import Controller


@dataclass
class PolicyRuntime:
    """A built policy: the simulation it runs in and the controller that drives it (None = kinematic replay)."""

    sim: object  # G1Sim
    controller: Controller | None


@dataclass(frozen=True)
class PolicySpec:
    spec: str
    name: str  # short, filesystem-safe; the key in results and tables
    kind: str
    path: str | None = None
    options: dict = field(default_factory=dict)

    def build(self) -> PolicyRuntime:
        return _BUILDERS[self.kind](self)


def bench_sim(model=None, decimation: int | None = None):
    from omniclone.embodiment.timing import DECIMATION
    from omniclone.sim import G1Sim, G1SimConfig

    # mjlab's G1 body (no head): what trackers are trained on
    return G1Sim(G1SimConfig(with_head=False, decimation=decimation or DECIMATION), model=model)


def _oracle(spec: PolicySpec) -> PolicyRuntime:
    return PolicyRuntime(bench_sim(), None)


def _hold(spec: PolicySpec) -> PolicyRuntime:
    from omniclone.controller.base import HoldController

    return PolicyRuntime(bench_sim(), HoldController())


def _replay(spec: PolicySpec) -> PolicyRuntime:
    from omniclone.controller.base import JointReplayController

    return PolicyRuntime(bench_sim(), JointReplayController())


def _twist2(spec: PolicySpec) -> PolicyRuntime:
    from omniclone.bench.adapters.twist2 import DECIMATION, Twist2Controller, twist2_model

    controller = Twist2Controller(spec.path, lookahead=int(spec.options.get("lookahead", 1)))
    return PolicyRuntime(bench_sim(twist2_model(), DECIMATION), controller)


def _holosoma(spec: PolicySpec) -> PolicyRuntime:
    from omniclone.bench.adapters.holosoma import HolosomaController, holosoma_model

    return PolicyRuntime(bench_sim(holosoma_model()), HolosomaController(spec.path))


def _tracker(spec: PolicySpec) -> PolicyRuntime:
    from omniclone.controller.tracker import TrackerController

    if Path(spec.path).suffix != ".onnx":
        raise PolicySpecError(f"{spec.spec}: the runner takes exported trackers (.onnx); `omniclone bench run` exports .pt checkpoints first")
    return PolicyRuntime(bench_sim(), TrackerController(spec.path))


def _default_tracker(spec: PolicySpec) -> PolicyRuntime:
    from omniclone.controller.tracker import default_tracker

    return PolicyRuntime(bench_sim(), default_tracker())


_BUILDERS: dict[str, Callable[[PolicySpec], PolicyRuntime]] = {
    "oracle": _oracle,
    "hold": _hold,
    "replay": _replay,
    "twist2": _twist2,
    "holosoma": _holosoma,
    "tracker": _tracker,
    "default": _default_tracker,
}
_NEEDS_PATH = {"twist2", "holosoma", "tracker"}


def parse_policy(spec: str) -> PolicySpec:
    """A PolicySpec from `kind[:path]` or a bare checkpoint path; clear errors for unknown kinds and missing files."""
    spec = spec.strip()
    kind, _, rest = spec.partition(":")
    if kind in _BUILDERS and not (len(kind) == 1 and rest.startswith("\\")):
        path = rest or None
    elif Path(spec).suffix in (".onnx", ".pt", ".pth"):
        kind, path = "tracker", spec
    else:
        raise PolicySpecError(f"unknown policy spec {spec!r}; use one of oracle, hold, replay, twist2:PATH.onnx, holosoma:PATH.onnx, tracker:PATH, or a checkpoint path")
    if kind in _NEEDS_PATH:
        if not path:
            raise PolicySpecError(f"policy spec {spec!r}: {kind} needs a file, e.g. {kind}:path/to/policy.onnx")
        if not Path(path).is_file():
            raise PolicySpecError(f"policy spec {spec!r}: no such file {path}")
    elif path:
        raise PolicySpecError(f"policy spec {spec!r}: {kind} takes no file")
    name = kind if not path else f"{kind}-{re.sub(r'[^A-Za-z0-9_.-]+', '_', Path(path).stem)}"
    return PolicySpec(spec=spec, name=name, kind=kind, path=path)


def unique_names(specs: list[PolicySpec]) -> list[PolicySpec]:
    """Disambiguate equal names (two checkpoints with the same file name) by numbering."""
    seen: dict[str, int] = {}
    out = []
    for s in specs:
        n = seen.get(s.name, 0)
        seen[s.name] = n + 1
        out.append(s if n == 0 else PolicySpec(s.spec, f"{s.name}-{n + 1}", s.kind, s.path, s.options))
    return out
