"""`omniclone bench build|import|stats|run|report`: the OmniBench suite, its runner and its reports."""

from __future__ import annotations

import argparse
from pathlib import Path

from omniclone.commands._args import positive_float, positive_int


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "bench",
        help="OmniBench: build or import a stratified suite, run policies on it, write SR / MPJPE tables and radar plots",
        description="OmniBench: 6 categories x 3 levels of reference motions; any whole-body tracking policy in MuJoCo.",
    )
    sub = parser.add_subparsers(dest="bench_command", metavar="ACTION", title="actions")
    parser.set_defaults(handler=lambda args: parser.print_help() or 2)

    build = sub.add_parser("build", help="generate the procedural suite (18 strata x 20 clips, 90 frames at 30 Hz)")
    build.add_argument("--out", required=True, help="suite folder to write")
    build.add_argument("--seed", type=int, default=0, help="generator seed (the suite is a pure function of it)")
    build.add_argument("--workers", type=positive_int, help="processes (default: up to 2)")
    build.add_argument("--clips-per-stratum", type=positive_int, default=20, help="clips per stratum (default 20)")
    build.add_argument("--strata", nargs="+", metavar="CATEGORY/LEVEL", help="only these strata, e.g. walk/fast jump/high")
    build.set_defaults(handler=_build)

    imp = sub.add_parser(
        "import",
        help="stratify your own clips into a suite (cut into 3 s windows) and report what landed where",
        description="Cut motion files into suite-length windows, stratify each by root speed, root height and hand height, "
        "and write the windows that fit a stratum as a suite.",
    )
    imp.add_argument("clips", nargs="+", help="motion files (.csv LAFAN1-G1, .npz mjlab or OmniClone, .pkl GMR)")
    imp.add_argument("--out", required=True, help="suite folder to write")
    imp.add_argument("--window", type=positive_float, help="window length in seconds (default: 89 frames at 30 Hz)")
    imp.set_defaults(handler=_import)

    stats = sub.add_parser("stats", help="a suite's per-stratum statistics beside the paper's")
    stats.add_argument("suite")
    stats.set_defaults(handler=_stats)

    run = sub.add_parser(
        "run",
        help="track every clip of a suite with each policy in G1Sim; resumable",
        description="Policy specs: oracle, hold, replay, default (the shipped tracker), twist2:PATH.onnx, holosoma:PATH.onnx, tracker:PATH.onnx|PATH.pt (or a checkpoint path).",
    )
    run.add_argument("--suite", required=True)
    run.add_argument("--policy", action="append", required=True, metavar="SPEC", help="policy spec (repeat for several)")
    run.add_argument("--out", required=True, help="results folder (episodes are kept there; a rerun resumes)")
    run.add_argument("--workers", type=positive_int, help="processes (default: up to 2)")
    run.add_argument("--clips", nargs="+", metavar="ID", help="only these clip ids")
    run.set_defaults(handler=_run)

    report = sub.add_parser("report", help="rewrite the tables and plots of a results folder from its episodes")
    report.add_argument("results")
    report.set_defaults(handler=_report)


def _build(args: argparse.Namespace) -> int:
    import time

    from tqdm import tqdm

    from omniclone.bench.builder import GenerationError, build_suite, statistics_table
    from omniclone.bench.strata import Stratum
    from omniclone.commands import CommandError

    try:
        strata = [Stratum.parse(s) for s in args.strata] if args.strata else None
    except ValueError as exc:
        raise CommandError(str(exc)) from exc
    bar = tqdm(total=0, unit="clip", desc="bench build")

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    start = time.perf_counter()
    try:
        manifest = build_suite(args.out, args.seed, workers=args.workers, strata=strata, clips_per_stratum=args.clips_per_stratum, progress=progress)
    except GenerationError as exc:
        raise CommandError(str(exc)) from exc
    finally:
        bar.close()
    print(statistics_table(manifest))
    print(f"wrote {args.out}: {len(manifest.clips)} clips in {time.perf_counter() - start:.1f} s (seed {args.seed})")
    return 0


def _import(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from omniclone.bench.builder import import_clips, statistics_table
    from omniclone.commands import CommandError
    from omniclone.motion import MotionFormatError

    bar = tqdm(total=len(args.clips), unit="file", desc="bench import")
    try:
        manifest, rows = import_clips(args.clips, args.out, window_s=args.window, progress=lambda k, n: bar.update(k - bar.n))
    except (MotionFormatError, OSError, ValueError) as exc:
        raise CommandError(str(exc)) from exc
    finally:
        bar.close()
    print(import_table(rows))
    print()
    print(statistics_table(manifest))
    print(f"wrote {args.out}: {len(manifest.clips)} clips from {len(rows)} files")
    return 0


def import_table(rows) -> str:
    """Markdown: per source file, how many windows landed in each category (levels in brackets)."""
    from pathlib import Path

    from omniclone.bench.strata import Category

    cats = [c.value for c in Category]
    lines = ["| file | windows | " + " | ".join(Category(c).title for c in cats) + " | not a stratum |", "|---|---:|" + "---:|" * (len(cats) + 1)]
    for row in rows:
        cells = []
        for c in cats:
            levels = {k.split("/")[1]: n for k, n in row.counts.items() if k.startswith(c + "/")}
            total = sum(levels.values())
            cells.append(f"{total} ({', '.join(f'{lv[0].upper()}{n}' for lv, n in sorted(levels.items()))})" if total else "")
        other = sum(n for k, n in row.counts.items() if "/" not in k)
        lines.append(f"| {Path(row.source).name} | {row.windows} | " + " | ".join(cells) + f" | {other or ''} |")
    return "\n".join(lines)


def _stats(args: argparse.Namespace) -> int:
    from omniclone.bench.builder import statistics_table
    from omniclone.bench.errors import SuiteError
    from omniclone.bench.suite import load_manifest
    from omniclone.commands import CommandError

    try:
        manifest = load_manifest(args.suite)
    except SuiteError as exc:
        raise CommandError(str(exc)) from exc
    print(statistics_table(manifest))
    return 0


def _exported(spec, out: Path):
    """A tracker .pt checkpoint as the ONNX the runner loads (exported once into the results folder)."""
    from dataclasses import replace

    from omniclone.commands import CommandError

    if spec.kind != "tracker" or Path(spec.path).suffix == ".onnx":
        return spec
    from omniclone.train.evaluate import export_checkpoint_onnx

    target = out / "exported" / f"{spec.name}.onnx"
    if not target.is_file():
        target.parent.mkdir(parents=True, exist_ok=True)
        try:
            export_checkpoint_onnx(spec.path, target)
        except (ValueError, KeyError, RuntimeError, OSError) as exc:
            raise CommandError(f"{spec.path}: cannot export the tracker checkpoint to ONNX ({exc})") from exc
    return replace(spec, path=str(target))


def _run(args: argparse.Namespace) -> int:
    import time

    from tqdm import tqdm

    from omniclone.bench.errors import PolicySpecError, SuiteError
    from omniclone.bench.policies import parse_policy, unique_names
    from omniclone.bench.report import write_reports
    from omniclone.bench.runner import run_benchmark
    from omniclone.commands import CommandError

    try:
        specs = unique_names([parse_policy(s) for s in args.policy])
    except PolicySpecError as exc:
        raise CommandError(str(exc)) from exc
    specs = [_exported(s, Path(args.out)) for s in specs]
    bar = tqdm(total=0, unit="episode", desc="bench run")

    def progress(done: int, total: int, result) -> None:
        bar.total = total
        bar.update(done - bar.n)
        if result is not None:
            bar.set_postfix_str(f"{result.policy} {result.clip} {'ok' if result.success else 'fell' if result.fell else 'lost'}")

    start = time.perf_counter()
    try:
        results = run_benchmark(args.suite, specs, args.out, workers=args.workers, clips=args.clips, progress=progress)
    except (PolicySpecError, SuiteError) as exc:
        raise CommandError(str(exc)) from exc
    finally:
        bar.close()
    paths = write_reports(results, args.out, {s.name: s.spec for s in specs})
    print(paths["markdown"].read_text())
    print(f"{sum(len(v) for v in results.values())} episodes in {time.perf_counter() - start:.1f} s; wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


def _report(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from omniclone.bench.report import write_reports
    from omniclone.bench.runner import EPISODES_DIR, load_episode
    from omniclone.commands import CommandError

    root = Path(args.results)
    folders = sorted(p for p in (root / EPISODES_DIR).glob("*") if p.is_dir())
    if not folders:
        raise CommandError(f"{root}: no {EPISODES_DIR}/ folder with results (run `omniclone bench run` first)")
    results = {f.name: [r for r in (load_episode(p) for p in sorted(f.glob("*.json"))) if r is not None] for f in folders}
    specs = json.loads((root / "run.json").read_text()).get("policies", {}) if (root / "run.json").is_file() else {}
    paths = write_reports(results, root, specs)
    print(paths["markdown"].read_text())
    return 0
