"""OmniBench reports: per-stratum and overall scores as JSON and CSV, the paper-layout Markdown table,
radar plots of MPJPE and SR over the 18 strata with all policies overlaid."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from omniclone.bench.metrics import EpisodeResult, StratumScore, aggregate
from omniclone.bench.strata import STRATA, Category

OVERALL = "overall"
# The paper's table groups its six categories in two blocks of three.
TABLE_BLOCKS: tuple[tuple[Category, ...], ...] = (
    (Category.LOCO_MANIPULATION, Category.MANIPULATION, Category.SQUAT),
    (Category.WALK, Category.RUN, Category.JUMP),
)


def score_table(results: dict[str, list[EpisodeResult]]) -> dict[str, dict[str, StratumScore]]:
    """policy -> stratum key (and 'overall') -> score."""
    table: dict[str, dict[str, StratumScore]] = {}
    for policy, episodes in results.items():
        row = {}
        for stratum in STRATA:
            mine = [e for e in episodes if e.stratum == stratum.key]
            if mine:
                row[stratum.key] = aggregate(mine)
        row[OVERALL] = aggregate(episodes)
        table[policy] = row
    return table


def write_reports(results: dict[str, list[EpisodeResult]], out: str | Path, specs: dict[str, str] | None = None, title: str = "OmniBench") -> dict[str, Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = score_table(results)
    paths = {
        "json": out / "results.json",
        "csv": out / "results.csv",
        "markdown": out / "results.md",
        "radar_mpjpe": out / "radar_mpjpe.png",
        "radar_sr": out / "radar_sr.png",
    }
    payload = {
        "policies": {p: {"spec": (specs or {}).get(p), "strata": {k: s.as_dict() for k, s in row.items()}} for p, row in table.items()},
        "definitions": "DESIGN.md: SR = successful / all; MPJPE (mm) over successful episodes, tracked bodies, frames after the first",
    }
    paths["json"].write_text(json.dumps(payload, indent=1))
    with paths["csv"].open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["policy", "stratum", "episodes", "successes", "falls", "sr", "mpjpe_global_mm", "mpjpe_root_mm", "velocity_error_mps"])
        for policy, row in table.items():
            for key, s in row.items():
                w.writerow([policy, key, s.episodes, s.successes, s.falls, f"{s.sr:.4f}", _num(s.mpjpe_global_mm), _num(s.mpjpe_root_mm), _num(s.velocity_error, 4)])
    paths["markdown"].write_text(markdown_report(table, title))
    radar_plot(table, "mpjpe", paths["radar_mpjpe"])
    radar_plot(table, "sr", paths["radar_sr"])
    return paths


def _num(x, digits: int = 1) -> str:
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def paper_layout_table(table: dict[str, dict[str, StratumScore]], metric: str = "mpjpe_global_mm") -> str:
    """The paper's layout: a row per policy, SR | MPJPE per stratum, the best per column in bold."""
    blocks = []
    for block in TABLE_BLOCKS:
        strata = [s for s in STRATA if s.category in block]
        head = "| Policy | " + " | ".join(f"{s.title} SR | {s.title} MPJPE" for s in strata) + " |"
        rule = "|---|" + "---:|---:|" * len(strata)
        best_sr = {s.key: max((row[s.key].sr for row in table.values() if s.key in row), default=None) for s in strata}
        best_mp = {}
        for s in strata:
            vals = [getattr(row[s.key], metric) for row in table.values() if s.key in row and getattr(row[s.key], metric) is not None]
            best_mp[s.key] = min(vals) if vals else None
        lines = [head, rule]
        for policy, row in table.items():
            cells = []
            for s in strata:
                score = row.get(s.key)
                if score is None:
                    cells += ["-", "-"]
                    continue
                sr = f"{100 * score.sr:.0f}"
                mp = getattr(score, metric)
                mp_s = "-" if mp is None else f"{mp:.0f}"
                multi = len(table) > 1
                if multi and best_sr[s.key] is not None and score.sr == best_sr[s.key]:
                    sr = f"**{sr}**"
                if multi and mp is not None and mp == best_mp[s.key]:
                    mp_s = f"**{mp_s}**"
                cells += [sr, mp_s]
            lines.append(f"| {policy} | " + " | ".join(cells) + " |")
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


def markdown_report(table: dict[str, dict[str, StratumScore]], title: str = "OmniBench") -> str:
    overall = ["| Policy | episodes | SR % | falls | MPJPE global (mm) | MPJPE root-relative (mm) | velocity error (m/s) |", "|---|---:|---:|---:|---:|---:|---:|"]
    for policy, row in table.items():
        s = row[OVERALL]
        overall.append(f"| {policy} | {s.episodes} | {100 * s.sr:.1f} | {s.falls} | {_num(s.mpjpe_global_mm) or '-'} | {_num(s.mpjpe_root_mm) or '-'} | {_num(s.velocity_error, 3) or '-'} |")
    falls = ["| Policy | " + " | ".join(s.title for s in STRATA) + " |", "|---|" + "---:|" * len(STRATA)]
    for policy, row in table.items():
        falls.append(f"| {policy} | " + " | ".join(str(row[s.key].falls) if s.key in row else "-" for s in STRATA) + " |")
    return "\n\n".join(
        [
            f"# {title}",
            "SR (%) | global MPJPE (mm) per stratum; MPJPE over successful episodes; best per column in bold.",
            paper_layout_table(table, "mpjpe_global_mm"),
            "## Root-relative MPJPE (mm)",
            paper_layout_table(table, "mpjpe_root_mm"),
            "## Overall",
            "\n".join(overall),
            "## Falls per stratum (anchor height error > 0.25 m)",
            "\n".join(falls),
        ]
    ) + "\n"


def radar_plot(table: dict[str, dict[str, StratumScore]], metric: str, path: str | Path) -> None:
    """A radar chart over the 18 strata, one polygon per policy (metric: 'mpjpe' global or 'sr')."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    labels = [s.title.replace("Loco-manipulation", "Loco-manip.").replace("Manipulation", "Manip.") for s in STRATA]
    angles = np.linspace(0, 2 * np.pi, len(STRATA), endpoint=False)
    fig, ax = plt.subplots(figsize=(8, 8), subplot_kw={"polar": True})
    top = 0.0
    for policy, row in table.items():
        values = []
        for s in STRATA:
            score = row.get(s.key)
            if metric == "sr":
                v = 100.0 * score.sr if score else np.nan
            else:
                v = score.mpjpe_global_mm if score and score.mpjpe_global_mm is not None else np.nan
            values.append(v)
        values = np.array(values, dtype=float)
        top = max(top, np.nanmax(values) if np.isfinite(values).any() else 0.0)
        closed = np.append(values, values[0])
        ax.plot(np.append(angles, angles[0]), closed, marker="o", markersize=3, label=policy)
        ax.fill(np.append(angles, angles[0]), np.nan_to_num(closed), alpha=0.08)
    ax.set_xticks(angles)
    ax.set_xticklabels(labels, fontsize=8)
    if metric == "sr":
        ax.set_ylim(0, 100)
        ax.set_title("OmniBench success rate (%) per stratum", pad=20)
    else:
        ax.set_ylim(0, max(top * 1.1, 1.0))
        ax.set_title("OmniBench global MPJPE (mm) per stratum\n(successful episodes; gaps: no success)", pad=20)
    ax.legend(loc="upper right", bbox_to_anchor=(1.3, 1.1), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
