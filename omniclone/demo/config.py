"""The demo's settings, its stage names, and where its default human motion comes from."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

STAGES: tuple[str, ...] = ("retarget", "record", "vla", "bench", "report")

# Debian's assimp-testmodels (installed by scripts/bootstrap.sh) ships CMU and Biovision BVH files here.
ASSIMP_BVH_DIR = Path("/usr/share/assimp/models/BVH")
DEFAULT_BVH_NAME = "01_01.bvh"  # CMU subject 1: forward hops and turns, 31-joint rig, 120 fps
SHARED_DATA_ENV = "OMNICLONE_SHARED_DATA"
TASK = "pick_place"  # the task scene the record and vla stages run (embodiment.task_layout.TASK_NAMES)


class DemoInputError(ValueError):
    """A demo setting or input that cannot work (the message names the option and what to pass)."""


@dataclass(frozen=True)
class DemoConfig:
    """What `omniclone demo` runs; each field is the option of the same name (`--act-steps` sets `act_steps`)."""

    out: Path = Path("outputs/demo")
    bvh: Path | None = None  # None: the CMU clip of assimp-testmodels
    episodes: int = 3  # scripted pick_place episodes recorded (layout seeds 0..)
    act_steps: int = 300
    act_batch_size: int = 4
    eval_trials: int = 2  # `omniclone task eval` trials of the trained ACT (its layout seeds 1000..)
    eval_seconds: float = 15.0  # a trial's time limit (task eval --max-seconds)
    rollout_seconds: float | None = None  # the report's tracker video: None follows the whole retargeted clip
    serve_chunk: int = 16
    serve_exec: int = 8
    bench_clips_per_stratum: int = 3
    skip: frozenset[str] = field(default_factory=frozenset)
    workers: int = 2

    def __post_init__(self) -> None:
        unknown = sorted(set(self.skip) - set(STAGES))
        if unknown:
            raise DemoInputError(f"--skip {','.join(unknown)}: unknown stage(s); the stages are {', '.join(STAGES)}")
        positive = {"--episodes": self.episodes, "--act-steps": self.act_steps, "--act-batch-size": self.act_batch_size,
                    "--eval-trials": self.eval_trials, "--eval-seconds": self.eval_seconds,
                    "--bench-clips-per-stratum": self.bench_clips_per_stratum, "--serve-chunk": self.serve_chunk,
                    "--serve-exec": self.serve_exec}
        for name, value in positive.items():
            if not value > 0:
                raise DemoInputError(f"{name} must be positive, got {value}")
        if self.rollout_seconds is not None and not self.rollout_seconds > 0:
            raise DemoInputError(f"--rollout-seconds must be positive, got {self.rollout_seconds}")
        if self.serve_exec > self.serve_chunk:
            raise DemoInputError(f"--serve-exec {self.serve_exec} is longer than --serve-chunk {self.serve_chunk}")

    def runs(self, stage: str) -> bool:
        """Whether `stage` runs (not named by --skip)."""
        return stage not in self.skip


def default_bvh() -> Path:
    """The BVH the demo retargets when none is given, with a clear error naming what to pass when there is none."""
    candidates = [ASSIMP_BVH_DIR / DEFAULT_BVH_NAME]
    shared = os.environ.get(SHARED_DATA_ENV)
    if shared:
        candidates.append(Path(shared) / "bvh" / DEFAULT_BVH_NAME)
    for path in candidates:
        if path.is_file():
            return path
    raise DemoInputError(
        f"no human motion capture to retarget: {candidates[0]} is missing (Debian/Ubuntu package assimp-testmodels, which "
        "scripts/bootstrap.sh installs when run as root: `sudo apt-get install assimp-testmodels`). "
        "Pass --bvh FILE with any BVH (CMU, LAFAN1, Mixamo, Biovision rigs)"
        + (f"; ${SHARED_DATA_ENV}/bvh has no {DEFAULT_BVH_NAME} either" if shared else "")
    )


def resolve_bvh(bvh: Path | None) -> Path:
    if bvh is None:
        return default_bvh()
    path = Path(bvh).expanduser()
    if not path.is_file():
        raise DemoInputError(f"--bvh {path}: no such file")
    if path.suffix.lower() != ".bvh":
        raise DemoInputError(f"--bvh {path}: expected a .bvh motion capture file")
    return path
