"""The OmniBench runner: every policy on every clip of a suite, episodes in parallel processes, resumable.

Each finished episode is written at once to RESULTS/episodes/<policy>/<clip>.json; a rerun skips the
episodes already there, so an interrupted run continues where it stopped. Each file records what it
was run from (the spec, a digest of the clip file and of the policy file); an episode whose clip or
policy has changed since (a new checkpoint under the same name, another suite in the same folder)
runs again.
"""

from __future__ import annotations

import hashlib
import json
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from omniclone.bench.errors import SuiteError
from omniclone.bench.metrics import EpisodeResult
from omniclone.bench.policies import PolicySpec
from omniclone.bench.suite import ClipEntry, load_manifest
from omniclone.bench.workers import worker_context

EPISODES_DIR = "episodes"


@dataclass(frozen=True)
class EpisodeTask:
    suite: str
    clip: ClipEntry
    policy: PolicySpec
    provenance: str = ""  # digest of (spec, clip file, policy file): what the stored result must match

    def result_path(self, out: Path) -> Path:
        return out / EPISODES_DIR / self.policy.name / f"{self.clip.id}.json"


def _file_digest(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _policy_file(policy: PolicySpec) -> Path | None:
    if policy.path:
        return Path(policy.path)
    if policy.kind == "default":
        from omniclone.controller.tracker import default_tracker_path

        return default_tracker_path()
    return None


def _provenance(policy_digest: str, clip_digest: str, spec: str) -> str:
    return hashlib.sha256(f"{spec}\0{policy_digest}\0{clip_digest}".encode()).hexdigest()[:16]


_RUNTIMES: dict[str, object] = {}


def _run_task(task: EpisodeTask, out: str) -> EpisodeResult:
    """Worker side: build the policy once per process, run the episode, write its JSON."""
    from omniclone.bench.episode import run_episode
    from omniclone.bench.suite import read_clip

    runtime = _RUNTIMES.get(task.policy.spec)
    if runtime is None:
        runtime = task.policy.build()
        _RUNTIMES[task.policy.spec] = runtime
    clip = read_clip(task.suite, task.clip)
    result = run_episode(runtime, clip, policy=task.policy.name, clip_id=task.clip.id, stratum=task.clip.stratum.key)
    path = task.result_path(Path(out))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(result.as_dict() | {"spec": task.policy.spec, "provenance": task.provenance}))
    tmp.replace(path)
    return result


def _init_worker() -> None:
    os.environ["OMP_NUM_THREADS"] = "1"


def load_episode(path: Path, provenance: str | None = None) -> EpisodeResult | None:
    """A stored episode; None when torn, foreign, or (given `provenance`) run from another clip or policy."""
    try:
        raw = json.loads(path.read_text())
        raw.pop("spec", None)
        stored = raw.pop("provenance", None)
        if provenance is not None and stored != provenance:
            return None
        return EpisodeResult(**raw)
    except (OSError, ValueError, TypeError):
        return None  # a torn or foreign file: the episode runs again


def run_benchmark(
    suite: str | Path,
    policies: list[PolicySpec],
    out: str | Path,
    *,
    workers: int | None = None,
    clips: list[str] | None = None,
    progress: Callable[[int, int, EpisodeResult | None], None] | None = None,
) -> dict[str, list[EpisodeResult]]:
    """All (policy, clip) episodes, reusing finished ones; returns results per policy name."""
    suite = Path(suite)
    out = Path(out)
    manifest = load_manifest(suite)
    entries = manifest.clips if clips is None else [c for c in manifest.clips if c.id in set(clips)]
    if not entries:
        raise SuiteError(f"{suite}: no clips to run")
    out.mkdir(parents=True, exist_ok=True)
    (out / "run.json").write_text(json.dumps({"suite": str(suite.resolve()), "policies": {p.name: p.spec for p in policies}}, indent=1))
    results: dict[str, list[EpisodeResult]] = {p.name: [] for p in policies}
    todo: list[EpisodeTask] = []
    clip_digests = {e.id: _file_digest(suite / e.path) if (suite / e.path).is_file() else "missing" for e in entries}
    for policy in policies:
        policy_file = _policy_file(policy)
        policy_digest = _file_digest(policy_file) if policy_file is not None and policy_file.is_file() else ""
        for entry in entries:
            task = EpisodeTask(str(suite), entry, policy, _provenance(policy_digest, clip_digests[entry.id], policy.spec))
            done = load_episode(task.result_path(out), task.provenance) if task.result_path(out).is_file() else None
            if done is not None:
                results[policy.name].append(done)
            else:
                todo.append(task)
    total = len(entries) * len(policies)
    finished = total - len(todo)
    if progress:
        progress(finished, total, None)
    workers = workers or min(os.cpu_count() or 1, 2)
    if workers <= 1 or len(todo) <= 1:
        for task in todo:
            r = _run_task(task, str(out))
            results[task.policy.name].append(r)
            finished += 1
            if progress:
                progress(finished, total, r)
    else:
        # policies first: each worker builds a policy once and reuses it for its share of clips
        with ProcessPoolExecutor(max_workers=workers, initializer=_init_worker, mp_context=worker_context()) as pool:
            futures = [pool.submit(_run_task, t, str(out)) for t in todo]
            for fut in as_completed(futures):
                r = fut.result()
                results[r.policy].append(r)
                finished += 1
                if progress:
                    progress(finished, total, r)
    order = {e.id: i for i, e in enumerate(entries)}
    for name in results:
        results[name].sort(key=lambda r: order.get(r.clip, 0))
    return results
