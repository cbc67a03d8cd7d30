"""OmniBench figures: suite build time, and the wall time of a full 360-clip run per policy on 2 cores.

Goals (OmniBench issue): `omniclone bench build` < 2 minutes; a full 360-clip run for one policy on
2 cores < 10 minutes. Also records the scores of the reference policies (oracle, hold), of the shipped
default tracker and, when
../shared/data holds it, TWIST2's OmniBench table beside the paper's TWIST2 figures.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import resource  # noqa: E402
import shutil  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from _report import shared_data, verdict, write_section  # noqa: E402
from omniclone.bench.builder import build_suite, statistics_table  # noqa: E402
from omniclone.bench.policies import parse_policy  # noqa: E402
from omniclone.bench.report import OVERALL, paper_layout_table, score_table  # noqa: E402
from omniclone.bench.runner import run_benchmark  # noqa: E402

BUILD_GOAL_S = 120.0
RUN_GOAL_S = 600.0
WORKERS = 2
# The paper's range for TWIST2 across the 18 strata (DESIGN.md); its per-stratum row is not in our docs.
PAPER_TWIST2_MPJPE_MM = (151, 211)


def cpu_seconds() -> float:
    """CPU time of this process and its finished children (the worker processes)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def load_average() -> str:
    try:
        return ", ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def root_relative_against(table: dict, ours: str, theirs: str | None) -> str:
    """The tracker issue's check: our root-relative MPJPE <= TWIST2's on every stratum where both succeed."""
    if theirs is None or ours not in table:
        return "(TWIST2 not run: its root-relative comparison is left out.)"
    both = [k for k in table[ours] if k != OVERALL and k in table[theirs]
            and table[ours][k].mpjpe_root_mm is not None and table[theirs][k].mpjpe_root_mm is not None]
    worse = [f"{k} ({table[ours][k].mpjpe_root_mm:.1f} vs {table[theirs][k].mpjpe_root_mm:.1f} mm)" for k in both
             if table[ours][k].mpjpe_root_mm > table[theirs][k].mpjpe_root_mm]
    goal = "met" if not worse else "**missed**"
    return (f"Root-relative MPJPE of `{ours}` <= `{theirs}` on every stratum where both succeed: {goal} "
            f"({len(both) - len(worse)} of {len(both)} strata)" + (f"; higher on {', '.join(worse)}." if worse else "."))


def main() -> None:
    work = Path(tempfile.mkdtemp(prefix="omnibench_"))
    try:
        suite = work / "suite"
        start, cpu = time.perf_counter(), cpu_seconds()
        manifest = build_suite(suite, seed=0, workers=WORKERS)
        build_s = time.perf_counter() - start
        cpu_used = {"build": cpu_seconds() - cpu}
        print(f"suite build: {len(manifest.clips)} clips in {build_s:.1f} s")
        specs = ["oracle", "hold", "default"]
        data = shared_data()
        twist2 = data / "baselines" / "twist2_1017_20k.onnx" if data else None
        if twist2 is not None and twist2.is_file():
            specs.append(f"twist2:{twist2}")
        timings, results = {}, {}
        for spec in specs:
            policy = parse_policy(spec)
            start, cpu = time.perf_counter(), cpu_seconds()
            out = run_benchmark(suite, [policy], work / "results" / policy.name, workers=WORKERS)
            timings[policy.name] = time.perf_counter() - start
            cpu_used[policy.name] = cpu_seconds() - cpu
            results.update(out)
            print(f"{policy.name}: {len(out[policy.name])} episodes in {timings[policy.name]:.1f} s", flush=True)
        table = score_table(results)
        rows = [
            f"| step | wall time | CPU time, all processes | CPU / {WORKERS} (wall time on {WORKERS} free cores) | goal (wall) | verdict |",
            "|---|---:|---:|---:|---:|---|",
            f"| `omniclone bench build --seed 0` (360 clips, {WORKERS} processes) | {build_s:.1f} s | {cpu_used['build']:.1f} s | {cpu_used['build'] / WORKERS:.1f} s "
            f"| < {BUILD_GOAL_S:.0f} s | {verdict(build_s, BUILD_GOAL_S, higher_is_better=False)} |",
        ]
        for name, seconds in timings.items():
            rows.append(
                f"| full 360-clip run, `{name}` ({WORKERS} processes) | {seconds:.1f} s | {cpu_used[name]:.1f} s | {cpu_used[name] / WORKERS:.1f} s "
                f"| < {RUN_GOAL_S:.0f} s | {verdict(seconds, RUN_GOAL_S, higher_is_better=False)} |"
            )
        overall = ["| policy | SR % | falls | global MPJPE (mm) | root-relative MPJPE (mm) |", "|---|---:|---:|---:|---:|"]
        for name, row in table.items():
            s = row[OVERALL]
            fmt = lambda x: "-" if x is None else f"{x:.1f}"  # noqa: E731
            overall.append(f"| {name} | {100 * s.sr:.1f} | {s.falls} | {fmt(s.mpjpe_global_mm)} | {fmt(s.mpjpe_root_mm)} |")
        body = "\n".join(
            [
                "\n".join(rows),
                "",
                f"Machine load average at the end (1, 5, 15 min): {load_average()}. The machine is shared with other jobs: "
                "wall times stretch with the load; CPU time divided by the worker count is what two free cores would take.",
                "",
                "Suite statistics beside the paper's (within 10 % required):",
                "",
                statistics_table(manifest),
                "",
                "Overall scores:",
                "",
                "\n".join(overall),
                "",
                "Per stratum, SR (%) | global MPJPE (mm), the paper's layout (best per column in bold):",
                "",
                paper_layout_table(table),
                "",
                f"The paper reports TWIST2 at {PAPER_TWIST2_MPJPE_MM[0]}-{PAPER_TWIST2_MPJPE_MM[1]} mm MPJPE across its 18 strata "
                "(its suite, its simulator); the rows above are TWIST2 on this procedural suite in G1Sim.",
                "",
                "Per stratum, SR (%) | root-relative MPJPE (mm):",
                "",
                paper_layout_table(table, metric="mpjpe_root_mm"),
                "",
                root_relative_against(table, "default", next((n for n in table if n.startswith("twist2")), None)),
            ]
        )
        write_section("omnibench", "OmniBench: suite build and full runs", body)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
