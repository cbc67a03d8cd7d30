"""An OmniBench suite on disk: a folder of clips and a versioned manifest (category, level, source, seed, statistics).

    SUITE/manifest.json
    SUITE/clips/<category>/<level>/<clip id>.npz   (OmniClone motion npz, 30 Hz)

The manifest's `format` and `version` name the layout; `statistics` holds each stratum's mean of
its levelling statistic beside the paper's value, and each clip entry its own statistics.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from omniclone.bench.errors import SuiteError
from omniclone.bench.strata import PAPER_STATISTICS, STATISTIC_TOLERANCE, STRATA, Stratum
from omniclone.motion.clip import MotionClip
from omniclone.motion.io import load_motion, save_motion

SUITE_FORMAT = "omnibench-suite"
SUITE_VERSION = 1
MANIFEST = "manifest.json"


@dataclass
class ClipEntry:
    id: str
    path: str  # relative to the suite folder
    category: str
    level: str
    source: str  # "procedural" or the file (and time span) it was cut from
    seed: list[int] | None  # the generator's seed sequence (procedural clips)
    frames: int
    fps: float
    statistics: dict[str, float]
    validity: dict | None = None
    params: dict | None = None

    @property
    def stratum(self) -> Stratum:
        return Stratum.parse(f"{self.category}/{self.level}")


@dataclass
class SuiteManifest:
    name: str
    created_by: str
    seed: int | None
    clips: list[ClipEntry] = field(default_factory=list)
    format: str = SUITE_FORMAT
    version: int = SUITE_VERSION
    generator: str | None = None
    statistics: dict[str, dict] = field(default_factory=dict)

    def by_stratum(self) -> dict[Stratum, list[ClipEntry]]:
        out: dict[Stratum, list[ClipEntry]] = {s: [] for s in STRATA}
        for c in self.clips:
            out[c.stratum].append(c)
        return out

    def refresh_statistics(self) -> None:
        """Per-stratum mean of the levelling statistic beside the paper's, and whether it is within tolerance."""
        stats = {}
        for stratum, entries in self.by_stratum().items():
            values = [e.statistics[stratum.statistic.value] for e in entries]
            paper = PAPER_STATISTICS[stratum]
            mean = float(np.mean(values)) if values else None
            stats[stratum.key] = {
                "statistic": stratum.statistic.value,
                "clips": len(values),
                "mean": mean,
                "paper": paper,
                "relative_error": None if mean is None else (mean - paper) / paper,
                "within_tolerance": None if mean is None else abs(mean - paper) <= STATISTIC_TOLERANCE * paper,
            }
        self.statistics = stats

    def to_json(self) -> dict:
        return asdict(self)


def save_manifest(manifest: SuiteManifest, folder: str | Path) -> Path:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / MANIFEST
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(manifest.to_json(), indent=1))
    tmp.replace(path)
    return path


def load_manifest(folder: str | Path) -> SuiteManifest:
    folder = Path(folder)
    path = folder / MANIFEST
    if not path.is_file():
        raise SuiteError(f"{folder}: no {MANIFEST} (expected an OmniBench suite folder made by `omniclone bench build` or `bench import`)")
    try:
        raw = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise SuiteError(f"{path}: not valid JSON ({exc})") from exc
    if raw.get("format") != SUITE_FORMAT:
        raise SuiteError(f"{path}: format {raw.get('format')!r}, expected {SUITE_FORMAT!r}")
    if int(raw.get("version", -1)) > SUITE_VERSION:
        raise SuiteError(f"{path}: suite version {raw.get('version')} is newer than this OmniClone reads (<= {SUITE_VERSION})")
    try:
        clips = [ClipEntry(**c) for c in raw.pop("clips")]
        manifest = SuiteManifest(clips=clips, **raw)
        for c in clips:
            c.stratum  # validates category/level
    except (TypeError, ValueError, KeyError) as exc:
        raise SuiteError(f"{path}: malformed manifest ({exc})") from exc
    return manifest


def clip_path(entry: ClipEntry) -> str:
    return f"clips/{entry.category}/{entry.level}/{entry.id}.npz"


def write_clip(folder: str | Path, entry: ClipEntry, clip: MotionClip) -> None:
    save_motion(clip, Path(folder) / entry.path)


def read_clip(folder: str | Path, entry: ClipEntry) -> MotionClip:
    path = Path(folder) / entry.path
    if not path.is_file():
        raise SuiteError(f"{path}: clip {entry.id} listed in the manifest is missing")
    return load_motion(path)
