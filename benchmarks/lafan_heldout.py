"""Tracking on motion no tracker here was trained on: LAFAN1-G1 subject 3, cut and stratified by `omniclone bench import`.

The CPU recipe (recipes/tracker/cpu.yaml) trains on OmniBench generator seed 1 and LAFAN1-G1 subjects 1
and 2; subject 3 is held out for this check. Policies: the shipped default tracker, TWIST2 (its
teacher, when ../shared/data has it) and hold, on the same windows, in G1Sim at 50 Hz with OmniBench's
rules (fall: anchor height error > 0.25 m; failure: mean body error > 0.5 m).
Needs ../shared/data/lafan1_g1 (skipped with the reason otherwise).
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import shutil  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from _report import shared_data, write_section  # noqa: E402
from omniclone.bench.builder import import_clips  # noqa: E402
from omniclone.bench.policies import parse_policy  # noqa: E402
from omniclone.bench.metrics import aggregate  # noqa: E402
from omniclone.bench.runner import run_benchmark  # noqa: E402
from omniclone.bench.strata import Category  # noqa: E402
from omniclone.controller.export import read_metadata  # noqa: E402
from omniclone.controller.tracker import default_tracker_path  # noqa: E402

WORKERS = 2
HELD_OUT = "*_subject3.csv"


def main() -> int:
    data = shared_data()
    folder = data / "lafan1_g1" if data else None
    files = sorted(folder.glob(HELD_OUT)) if folder and folder.is_dir() else []
    if not files:
        print(f"skipped: no LAFAN1-G1 {HELD_OUT} files under ../shared/data/lafan1_g1")
        return 0
    work = Path(tempfile.mkdtemp(prefix="lafan_heldout_"))
    try:
        manifest, _ = import_clips(files, work / "suite")
        specs = ["default", "hold"]
        twist2 = data / "baselines" / "twist2_1017_20k.onnx"
        if twist2.is_file():
            specs.insert(1, f"twist2:{twist2}")
        results, timings = {}, {}
        for spec in specs:
            policy = parse_policy(spec)
            start = time.perf_counter()
            results.update(run_benchmark(work / "suite", [policy], work / "results" / policy.name, workers=WORKERS))
            timings[policy.name] = time.perf_counter() - start
            print(f"{policy.name}: {len(results[policy.name])} windows in {timings[policy.name]:.1f} s", flush=True)
        of = lambda episodes, c: [e for e in episodes if e.stratum.startswith(f"{c.value}/")]  # noqa: E731
        present = [c for c in Category if of(next(iter(results.values())), c)]
        fmt = lambda x: "-" if x is None else f"{x:.0f}"  # noqa: E731
        header = ("| policy | windows | SR % | falls | global MPJPE (mm) | root-relative MPJPE (mm) | "
                  + " | ".join(f"{c.title} SR % ({len(of(next(iter(results.values())), c))})" for c in present) + " |")
        rows = [header, "|---|---:|---:|---:|---:|---:|" + "---:|" * len(present)]
        for name, episodes in results.items():
            s = aggregate(episodes)
            rows.append(f"| {name} | {s.episodes} | {100 * s.sr:.1f} | {s.falls} | {fmt(s.mpjpe_global_mm)} | {fmt(s.mpjpe_root_mm)} | "
                        + " | ".join(f"{100 * aggregate(of(episodes, c)).sr:.0f}" for c in present) + " |")
        training = read_metadata(default_tracker_path()).get("training", {})
        body = "\n".join([
            f"{len(manifest.clips)} windows from {len(files)} files ({', '.join(f.stem for f in files)}), cut and stratified by "
            "`omniclone bench import`; G1Sim at 50 Hz, OmniBench's success rule. The default tracker's training data: "
            f"`{training.get('motion')}` (OmniBench seed 1 and LAFAN1-G1 subjects 1 and 2; method {training.get('method')}).",
            "",
            "\n".join(rows),
            "",
            "Wall time per policy: " + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items()) + f" ({WORKERS} processes).",
        ])
        write_section("lafan_heldout", "Held-out motion: LAFAN1-G1 subject 3", body)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
