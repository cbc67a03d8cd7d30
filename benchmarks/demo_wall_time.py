"""`omniclone demo` end to end with its defaults: wall time per stage against the 15-minute goal.

Runs the demo as a new user's `make demo` does (after set-up) in a fresh output folder, with the
interpreter running this script (`.venv/bin/python`), then reads the stage times and headline results
(the pick_place SR of the scripted operator and of ACT) from its `demo.json`.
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
        run = subprocess.run([sys.executable, "-m", "omniclone.cli", "demo", "--out", out], cwd=ROOT, capture_output=True, text=True)
        wall = time.perf_counter() - start
        if run.returncode != 0:
            raise SystemExit(f"omniclone demo failed ({run.returncode}):\n{run.stderr[-3000:]}")
        result = json.loads((Path(out) / "demo.json").read_text())
    timings = result["summary"]["timings_s"]
    stages = result["stages"]
    rows = ["| stage | wall time |", "|---|---:|"] + [f"| {name} | {seconds:.1f} s |" for name, seconds in timings.items()]
    rows.append(f"| **whole command** | **{wall:.1f} s** |")
    rec = stages["record"]
    facts = [
        f"- `omniclone demo` with its defaults: {wall / 60:.1f} min wall time vs goal < 15 min: {verdict(wall, GOAL_S, higher_is_better=False)} "
        f"(load average {load_before:.1f} at the start).",
        f"- Recording: {rec['episodes']} scripted {rec['task']} episodes (layout seeds {', '.join(str(f['task_seed']) for f in rec['per_episode'])}), "
        f"{rec['frames']} frames at {rec['fps']:g} fps with the head camera rendered; scripted operator SR "
        f"{100 * rec['success_rate']:.0f} % ({rec['successes']} of {rec['episodes']}); "
        f"{rec['robot']['deadline_misses']} deadline misses, {rec['robot']['falls']} falls, {rec['robot']['camera_dropped']} camera frames dropped.",
    ]
    for seed, why in rec["failures"].items():
        facts.append(f"  - layout {seed}: {why}")
    vla = stages.get("vla")
    if vla:
        t, e = vla["train"], vla["eval"]
        reasons = ", ".join(f"{n} x {why}" for why, n in e["failure_reasons"].items()) or "none"
        p50s = ", ".join(f"{r['inference_latency_ms_p50']:.0f}" for r in e["per_trial"] if r["inference_latency_ms_p50"] is not None)
        facts.append(
            f"- ACT ({Path(t['recipe']).name}): {t['steps']} steps x batch {t['batch_size']} in {t['wall_s']:.0f} s, loss "
            f"{t['first_loss']:.3g} -> {t['last_loss']:.3g}; `task eval` over {e['trials']} trials of up to {e['max_seconds']:g} s "
            f"(seeds {', '.join(map(str, e['seeds']))}): SR {100 * e['success_rate']:.0f} % ({e['successes']} of {e['trials']}); "
            f"failures {reasons}; chunks executed {', '.join(str(r['chunks_executed']) for r in e['per_trial'])}, "
            f"inference p50 {p50s} ms per trial."
        )
    body = "\n".join(rows) + "\n\n" + "\n".join(facts)
    print(body)
    write_section("demo_wall_time", "The main job: `omniclone demo` end to end (demo issue)", body)


if __name__ == "__main__":
    main()
