"""Policy specs for `omniclone bench run --policy SPEC`: what to build for each, in each worker process.

The grammar is every command's (`omniclone.controller.spec`), each controller in G1Sim set up for its
own actuation model, plus what only a benchmark runs:
    oracle              kinematic replay of the reference (MPJPE 0, SR 100: a check of the metric code)
    holosoma:PATH.onnx  holosoma's whole-body tracker (its own embedded motion; explicit PD, foot friction 1.0)
    tracker:PATH.pt     an rsl_rl checkpoint (`omniclone bench run` exports it to ONNX first); a bare PATH.pt too
"""

from __future__ import annotations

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
        return build_runtime(self)


def bench_sim(model=None, decimation: int | None = None, actuation=None):
    """G1Sim with mjlab's G1 body (no head), what trackers are trained on, in a controller's actuation model."""
    from omniclone.sim import G1Sim, G1SimConfig

    return G1Sim(G1SimConfig(with_head=False, decimation=decimation, actuation=actuation), model=model)


def _oracle(spec: PolicySpec) -> PolicyRuntime:
    return PolicyRuntime(bench_sim(), None)


def _holosoma(spec: PolicySpec) -> PolicyRuntime:
    from omniclone.bench.adapters.holosoma import HolosomaController, holosoma_model

    return PolicyRuntime(bench_sim(holosoma_model()), HolosomaController(spec.path))


def _controller(spec: PolicySpec) -> PolicyRuntime:
    """Any controller of the common grammar, in G1Sim set up for its actuation model."""
    from omniclone.controller.spec import ControllerSpec, build_controller
    from omniclone.embodiment.actuation import actuation_of

    if spec.kind == "tracker" and Path(spec.path).suffix != ".onnx":
        raise PolicySpecError(f"{spec.spec}: the runner takes exported trackers (.onnx); `omniclone bench run` exports .pt checkpoints first")
    try:
        controller = build_controller(ControllerSpec(spec.spec, spec.kind, spec.path, dict(spec.options)))
    except ValueError as exc:
        raise PolicySpecError(str(exc)) from None
    return PolicyRuntime(bench_sim(actuation=actuation_of(controller)), controller)


_BUILDERS: dict[str, Callable[[PolicySpec], PolicyRuntime]] = {"oracle": _oracle, "holosoma": _holosoma}


def parse_policy(spec: str) -> PolicySpec:
    """A PolicySpec from the common policy-spec grammar (plus `oracle`, and tracker .pt checkpoints); clear errors."""
    from omniclone.controller.spec import ControllerSpecError, parse_controller_spec

    text = spec.strip()
    if Path(text.partition("?")[0]).suffix in (".pt", ".pth") and not text.startswith("tracker:"):
        text = f"tracker:{text}"
    try:
        parsed = parse_controller_spec(text, extra_kinds=("oracle",))
    except ControllerSpecError as exc:
        raise PolicySpecError(str(exc)) from None
    return PolicySpec(spec=parsed.text, name=parsed.name, kind=parsed.kind, path=parsed.path, options=dict(parsed.options))


def build_runtime(spec: PolicySpec) -> PolicyRuntime:
    return _BUILDERS.get(spec.kind, _controller)(spec)


def unique_names(specs: list[PolicySpec]) -> list[PolicySpec]:
    """Disambiguate equal names (two checkpoints with the same file name) by numbering."""
    seen: dict[str, int] = {}
    out = []
    for s in specs:
        n = seen.get(s.name, 0)
        seen[s.name] = n + 1
        out.append(s if n == 0 else PolicySpec(s.spec, f"{s.name}-{n + 1}", s.kind, s.path, s.options))
    return out
