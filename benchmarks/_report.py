"""Shared by every benchmark: machine facts, and writing one section of docs/benchmarks.md in place."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"
HEADER = """# OmniClone benchmarks

Each section is written by the benchmark named in it (`python benchmarks/<name>.py`), with the machine
and date of its last run. Goals come from the issues; a figure below its goal is marked **missed**.
"""


def machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()} {platform.release()}"


def write_section(name: str, title: str, body: str) -> None:
    """Replace (or append) the section `name` of docs/benchmarks.md with `body`, stamped with machine and date."""
    stamp = f"_Measured {_dt.date.today().isoformat()} on {machine()}._"
    section = f"<!-- BEGIN {name} -->\n## {title}\n\n{stamp}\n\n{body.strip()}\n\nReproduce: `.venv/bin/python benchmarks/{name}.py` (all: `make bench`)\n<!-- END {name} -->"
    text = DOC.read_text() if DOC.is_file() else HEADER
    pattern = re.compile(rf"<!-- BEGIN {re.escape(name)} -->.*?<!-- END {re.escape(name)} -->", re.S)
    text = pattern.sub(lambda _: section, text) if pattern.search(text) else text.rstrip() + "\n\n" + section + "\n"
    DOC.parent.mkdir(parents=True, exist_ok=True)
    DOC.write_text(text)


def verdict(value: float, goal: float, higher_is_better: bool = True) -> str:
    ok = value >= goal if higher_is_better else value <= goal
    return "met" if ok else "**missed**"


def shared_data() -> Path | None:
    path = Path(os.environ.get("OMNICLONE_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data"))
    return path if path.is_dir() else None
