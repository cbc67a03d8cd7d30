"""`omniclone demo` end to end with its defaults: wall time per stage against the 15-minute goal.

Runs the demo as a new user's `make demo` does (after set-up) in a fresh output folder, then reads
the stage times and headline results from its `demo.json`.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import verdict, write_section  # noqa: E402

GOAL_S = 15 * 60.0
ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="omniclone-demo-") as out:
        load_before = os.getloadavg()[0]
        start = time.perf_counter()
        run = subprocess.run([str(ROOT / ".venv" / "bin" / "omniclone"), "demo", "--out", out], cwd=ROOT, capture_output=True, text=True)
        wall = time.perf_counter() - start
        if run.returncode != 0:
            raise SystemExit(f"omniclone demo failed ({run.returncode}):\n{run.stderr[-3000:]}")
        result = json.loads((Path(out) / "demo.json").read_text())
    timings = result["summary"]["timings_s"]
    stages = result["stages"]
    rows = ["| stage | wall time |", "|---|---:|"] + [f"| {name} | {seconds:.1f} s |" for name, seconds in timings.items()]
    rows.append(f"| **whole command** | **{wall:.1f} s** |")
    serve = stages.get("vla", {}).get("serve", {})
    facts = [
        f"- `omniclone demo` with its defaults: {wall / 60:.1f} min wall time vs goal < 15 min: {verdict(wall, GOAL_S, higher_is_better=False)} "
        f"(load average {load_before:.1f} at the start).",
        f"- Dataset: {stages['record'].get('episodes')} episodes, {stages['record'].get('frames')} frames at {stages['record'].get('fps')} fps.",
    ]
    if serve:
        facts.append(
            f"- vla-serve --chunk {serve['chunk']} --exec {serve['exec']}: {serve['ticks']} ticks, {serve['deadline_misses']} deadline misses, "
            f"chunks executed / stale / invalid {serve['chunks_executed']} / {serve['chunks_stale']} / {serve['chunks_invalid']}, "
            f"inference p50 {serve['inference_latency_ms_p50']:.0f} ms."
        )
    body = "\n".join(rows) + "\n\n" + "\n".join(facts)
    print(body)
    write_section("demo_wall_time", "The main job: `omniclone demo` end to end (demo issue)", body)


if __name__ == "__main__":
    main()
