"""The scripted operator's success rate on each task scene, through the real teleop path, with the default tracker.

For each task, `omniclone task record TASK --episodes N` (UDP, receiver, FIFO, omniclone_g1 in lock-step,
LeRobot's record loop; head camera off, which the verdict does not depend on) from layout seed 0, and
every failure's reasons. Goal (issue 18): >= 90 % of 20 seeded episodes on each task.

    .venv/bin/python benchmarks/task_scripted_operator.py [--episodes 20] [--tasks pick_place,squat_pick_place]
    .venv/bin/python benchmarks/task_scripted_operator.py --from-summary DIR/meta/omniclone_task_summary.json ...
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

from _report import verdict, write_section  # noqa: E402

GOAL = 0.90


def measure(task: str, episodes: int) -> dict:
    from omniclone.tasks.record import RecordSettings, record_task

    with tempfile.TemporaryDirectory(prefix="omniclone-task-bench-") as tmp:
        return record_task(RecordSettings(task=task, root=Path(tmp) / task, episodes=episodes, seed=0, camera="none"),
                           progress=lambda done, total, f: print(f"{task} {done}/{total} seed {f['task_seed']}: "
                                                                 f"{'success' if f['task_success'] else f['task_failure']}", flush=True))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--tasks", default="pick_place,squat_pick_place")
    parser.add_argument("--from-summary", action="append", default=[], metavar="JSON",
                        help="use a finished `task record` run's meta/omniclone_task_summary.json instead of recording")
    args = parser.parse_args()
    results = [json.loads(Path(p).read_text()) for p in args.from_summary]
    done = {r["task"] for r in results}
    results += [measure(t, args.episodes) for t in args.tasks.split(",") if t and t not in done]
    rows = ["| task | episodes (layout seeds) | successes | SR (goal >= 90 %) | recording wall time | falls |", "|---|---:|---:|---:|---:|---:|"]
    reasons = []
    for r in results:
        seeds = r["seeds"]
        rows.append(f"| {r['task']} | {r['episodes']} ({seeds[0]}-{seeds[-1]}) | {r['successes']} | {100 * r['success_rate']:.0f} % "
                    f"{verdict(r['success_rate'], GOAL)} | {r['wall_s']:.0f} s | {r['robot'].get('falls')} |")
        for seed, why in r["failures"].items():
            reasons.append(f"- {r['task']}, seed {seed}: {why}")
    body = "\n".join([
        "The scripted operator (`omniclone task record`) through UDP, the receiver and FIFO into `omniclone_g1` (default tracker, "
        "lock-step sim) under LeRobot's record loop; verdict by the scene's success rule at each episode's end.",
        "", *rows, "", "Failures:", "", *(reasons or ["- none"]),
    ])
    print(body)
    write_section("task_scripted_operator", "Scripted pick-and-place operator (task scenes issue)", body)


if __name__ == "__main__":
    main()
