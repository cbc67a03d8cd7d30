"""Build an OmniBench suite: the procedural generator for all 18 strata, or stratified user clips.

`build_suite` is deterministic in its seed: every clip is a pure function of (seed, stratum, index)
(retries included), generated in worker processes and written in a fixed order.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable


from omniclone.bench.strata import CLIPS_PER_STRATUM, STRATA, Stratum, clip_statistic, clip_statistics
from omniclone.bench.suite import ClipEntry, SuiteManifest, clip_path, save_manifest, write_clip
from omniclone.bench.workers import worker_context
from omniclone.motion.clip import MotionClip

MAX_ATTEMPTS = 12
HAND_CALIBRATION_STEPS = 3
HAND_CALIBRATION_TOLERANCE = 0.008  # m between a clip's realised mean hand height and its target
GENERATOR_NAME = "omniclone-procedural-v1"


@dataclass
class GeneratedClip:
    entry: ClipEntry
    clip: MotionClip


class GenerationError(RuntimeError):
    """No valid clip after MAX_ATTEMPTS draws (names the stratum, index and the last problems)."""


_REALISER = None


def _realiser():
    global _REALISER
    if _REALISER is None:
        from omniclone.bench.motiongen.realise import Realiser

        _REALISER = Realiser()
    return _REALISER


def generate_clip(seed: int, stratum: Stratum, index: int, target: float) -> GeneratedClip:
    """One valid clip of `stratum` whose statistic is `target` (within the calibration tolerance)."""
    from omniclone.bench.motiongen.recipes import clip_rng, draw, shift_hands
    from omniclone.bench.motiongen.validity import check_validity
    from omniclone.bench.stratify import stratify

    realiser = _realiser()
    name = f"{stratum.category.value}_{stratum.level.value}_{index:02d}"
    problems: list[str] = []
    for attempt in range(MAX_ATTEMPTS):
        recipe = draw(stratum, target, clip_rng(seed, stratum, index, attempt), name)
        realised = realiser.realise(recipe.targets)
        if recipe.calibrate_hands:
            for _ in range(HAND_CALIBRATION_STEPS):
                error = clip_statistic(realised.clip, stratum.statistic) - target
                if abs(error) <= HAND_CALIBRATION_TOLERANCE:
                    break
                recipe = shift_hands(recipe, -error)
                realised = realiser.realise(recipe.targets)
        clip = realised.clip
        validity = check_validity(clip)
        assigned = stratify(clip).stratum
        problems = validity.problems()
        if assigned != stratum:
            problems.append(f"stratifies as {assigned.key if assigned else None}")
        if not problems:
            entry = ClipEntry(
                id=name,
                path="",
                category=stratum.category.value,
                level=stratum.level.value,
                source="procedural",
                seed=[int(seed), STRATA.index(stratum), int(index), int(attempt)],
                frames=clip.num_frames,
                fps=clip.fps,
                statistics=clip_statistics(clip) | {"target": float(target)},
                validity=validity.as_dict(),
                params=recipe.params,
            )
            entry.path = clip_path(entry)
            return GeneratedClip(entry, clip)
    raise GenerationError(f"{stratum.key} clip {index}: no valid motion in {MAX_ATTEMPTS} draws; last: {'; '.join(problems)}")


def _job(args) -> GeneratedClip:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    return generate_clip(*args)


def build_suite(
    out: str | Path,
    seed: int = 0,
    *,
    workers: int | None = None,
    strata: list[Stratum] | None = None,
    clips_per_stratum: int = CLIPS_PER_STRATUM,
    progress: Callable[[int, int], None] | None = None,
) -> SuiteManifest:
    """Generate the procedural suite into `out` (deterministic in `seed`)."""
    from omniclone.bench.motiongen.recipes import target_values

    out = Path(out)
    strata = list(STRATA) if strata is None else strata
    jobs = []
    for stratum in strata:
        targets = target_values(stratum, seed)
        jobs += [(seed, stratum, i, float(targets[i])) for i in range(clips_per_stratum)]
    workers = workers or min(os.cpu_count() or 1, 2)
    results: list[GeneratedClip] = []
    start = time.perf_counter()
    if workers <= 1:
        for k, job in enumerate(jobs):
            results.append(_job(job))
            if progress:
                progress(k + 1, len(jobs))
    else:
        with ProcessPoolExecutor(max_workers=workers, mp_context=worker_context()) as pool:
            for k, result in enumerate(pool.map(_job, jobs, chunksize=2)):
                results.append(result)
                if progress:
                    progress(k + 1, len(jobs))
    manifest = SuiteManifest(name=out.name, created_by="omniclone bench build", seed=seed, generator=GENERATOR_NAME)
    for r in results:
        write_clip(out, r.entry, r.clip)
        manifest.clips.append(r.entry)
    manifest.refresh_statistics()
    manifest.statistics["_build"] = {"seconds": time.perf_counter() - start, "workers": workers}
    save_manifest(manifest, out)
    return manifest


@dataclass
class ImportRow:
    """Where one source file's windows landed."""

    source: str
    windows: int
    counts: dict[str, int]  # stratum key or rejection reason -> windows


def import_clips(
    paths: list[str | Path],
    out: str | Path,
    *,
    window_s: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[SuiteManifest, list[ImportRow]]:
    """Cut user clips into suite-length windows, stratify each, and write the kept ones as a suite."""
    from omniclone.bench.stratify import WINDOW_S, stratify, windows
    from omniclone.motion.io import load_motion

    out = Path(out)
    manifest = SuiteManifest(name=out.name, created_by="omniclone bench import", seed=None, generator=None)
    rows: list[ImportRow] = []
    for k, path in enumerate(paths):
        path = Path(path)
        clip = load_motion(path)
        counts: dict[str, int] = {}
        pieces = windows(clip, window_s or WINDOW_S)
        for start, piece in pieces:
            assignment = stratify(piece)
            key = assignment.stratum.key if assignment.stratum else assignment.reason
            counts[key] = counts.get(key, 0) + 1
            if assignment.stratum is None:
                continue
            s = assignment.stratum
            clip_id = f"{path.stem}_{int(round(start * 100)):06d}"
            entry = ClipEntry(
                id=clip_id,
                path="",
                category=s.category.value,
                level=s.level.value,
                source=f"{path}@{start:.2f}-{start + piece.duration:.2f}s",
                seed=None,
                frames=piece.num_frames,
                fps=piece.fps,
                statistics=clip_statistics(piece),
            )
            entry.path = clip_path(entry)
            piece.name = clip_id
            write_clip(out, entry, piece)
            manifest.clips.append(entry)
        rows.append(ImportRow(str(path), len(pieces), counts))
        if progress:
            progress(k + 1, len(paths))
    manifest.refresh_statistics()
    save_manifest(manifest, out)
    return manifest, rows


def statistics_table(manifest: SuiteManifest) -> str:
    """Per-stratum statistic of the suite beside the paper's (Markdown)."""
    lines = ["| stratum | statistic | clips | suite mean | paper | difference |", "|---|---|---:|---:|---:|---:|"]
    for stratum in STRATA:
        st = manifest.statistics.get(stratum.key)
        if not st or st["mean"] is None:
            lines.append(f"| {stratum.title} | {stratum.statistic.label} | 0 | - | {stratum.paper_value:.2f} | - |")
            continue
        mark = "" if st["within_tolerance"] else " **outside 10 %**"
        lines.append(
            f"| {stratum.title} | {stratum.statistic.label} | {st['clips']} | {st['mean']:.3f} | {st['paper']:.2f} | {100 * st['relative_error']:+.1f} %{mark} |"
        )
    return "\n".join(lines)
