"""Tracker policy latency, batch 1, onnxruntime on one CPU core: student (transformer), its MLP variant, the teacher.

Goal (tracker issue): student p99 <= 1 ms. The student is also exported with its weights stored as
float16 and int8 (the storages `export_policy_onnx` offers; folded to float32 at load, so the cost
should not move), and the shipped default tracker is timed as it is. Also the whole
`TrackerController.act` (observation building with numpy + policy) for the student, which is what
a 50 Hz loop pays.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from _report import verdict, write_section  # noqa: E402
from omniclone.controller.export import export_policy_onnx, policy_metadata  # noqa: E402
from omniclone.controller.models import count_parameters  # noqa: E402
from omniclone.controller.observations import layout_for  # noqa: E402
from omniclone.controller.onnx_policy import OnnxPolicy  # noqa: E402
from omniclone.controller.export import read_metadata  # noqa: E402
from omniclone.controller.tracker import TrackerController, default_tracker_path  # noqa: E402
from omniclone.sim import G1Sim, G1SimConfig  # noqa: E402
from omniclone.train.evaluate import build_policy_model  # noqa: E402

GOAL_P99_MS = 1.0
GOAL_ACT_P99_MS = 1.5  # the whole TrackerController.act (tracker issue)
RUNS = 3000
PACED_RUNS = 520  # 10 s of 50 Hz periods; the first 20 are left out


def percentiles(fn, runs: int = RUNS) -> tuple[float, float]:
    for _ in range(200):
        fn()
    times = np.empty(runs)
    for i in range(runs):
        t = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - t
    return float(np.percentile(times, 50) * 1e3), float(np.percentile(times, 99) * 1e3)


def main() -> None:
    rows = []
    tmp = Path(tempfile.mkdtemp())
    rng = np.random.default_rng(0)
    shipped = default_tracker_path()
    cases = [
        ("student (transformer)", "student", "transformer", "float32"),
        ("student (transformer), weights float16", "student", "transformer", "float16"),
        ("student (transformer), weights int8", "student", "transformer", "int8"),
        ("student MLP variant", "student", "mlp", "float32"),
        ("teacher (transformer)", "teacher", "transformer", "float32"),
    ]
    for name, kind, arch, weights in cases:
        model = build_policy_model(kind, arch)
        layout = layout_for(kind)
        path = export_policy_onnx(model, tmp / f"{kind}_{arch}_{weights}.onnx", policy_metadata(layout, arch), weights=weights)
        rows.append((name, count_parameters(model), path, *timed(path, rng)))
    rows.append((f"shipped default tracker (`student.onnx`, weights {read_metadata(shipped)['weights']})", onnx_parameters(shipped), shipped, *timed(shipped, rng)))
    controller = TrackerController(shipped)
    clip = _standing_clip()
    state = G1Sim(G1SimConfig(with_head=False)).reset(clip.frame(0))
    # as a stream delivers frames: each call's window slides by one new frame (no link poses), whose FK runs inside
    frames = [clip.frame(k % clip.num_frames, with_bodies=False) for k in range(1200 + controller.horizon + 1)]
    controller.reset(state, frames[: controller.horizon + 1])
    calls = iter(range(len(frames)))

    def act_on_next_window() -> None:
        i = next(calls)
        controller.act(state, frames[i : i + controller.horizon + 1])

    c50, c99 = percentiles(act_on_next_window, runs=1000)
    print(f"TrackerController.act (shipped student, a window sliding by one new frame: its FK + observation + policy): p50 {c50:.3f} ms  p99 {c99:.3f} ms")
    controller.reset(state, frames[: controller.horizon + 1])
    calls = iter(range(len(frames)))
    paced = []
    for _ in range(PACED_RUNS):  # one call per 50 Hz period, the CPU idle between: caches cool as in a control loop
        time.sleep(0.02)
        t = time.perf_counter()
        act_on_next_window()
        paced.append(time.perf_counter() - t)
    p50_paced, p99_paced = (float(np.percentile(paced[20:], q) * 1e3) for q in (50, 99))
    print(f"TrackerController.act, one call per 20 ms: p50 {p50_paced:.3f} ms  p99 {p99_paced:.3f} ms")
    lines = [
        "| policy (batch 1, 1 thread) | parameters | ONNX file | p50 | p99 | goal p99 |",
        "|---|---|---|---|---|---|",
    ]
    for name, n, path, p50, p99 in rows:
        goal = f"<= {GOAL_P99_MS:g} ms: {verdict(p99, GOAL_P99_MS, higher_is_better=False)}" if "student" in name else "-"
        lines.append(f"| {name} | {n / 1e6:.2f} M | {path.stat().st_size / 1e6:.1f} MB | {p50:.3f} ms | {p99:.3f} ms | {goal} |")
    lines.append(f"| `TrackerController.act`, shipped student (window sliding by one new frame per call: its FK + observation + policy) | | | {c50:.3f} ms | {c99:.3f} ms | "
                 f"<= {GOAL_ACT_P99_MS:g} ms: {verdict(c99, GOAL_ACT_P99_MS, higher_is_better=False)} |")
    lines.append(f"| the same, one call per 20 ms period (idle between, as in a 50 Hz loop) | | | {p50_paced:.3f} ms | {p99_paced:.3f} ms | "
                 f"<= {GOAL_ACT_P99_MS:g} ms: {verdict(p99_paced, GOAL_ACT_P99_MS, higher_is_better=False)} |")
    body = "\n".join(lines) + (
        "\n\nonnxruntime CPU provider, `intra_op_num_threads=1`, sequential execution, OMP_NUM_THREADS=1; "
        f"{RUNS} calls after 200 warm-up calls ({PACED_RUNS - 20} for the paced row: after a 20 ms idle period the caches are cold, which is what a control loop meets). The MLP variant (512-256-128, ELU) reads the same student observation. "
        "The float16 and int8 rows store the same (untrained) student's weights that way; `OnnxPolicy` folds them to float32 "
        "when it loads the file, so the same float32 graph runs. p99 moves with the load of this shared machine."
    )
    write_section("tracker_inference_latency", "Tracker policy latency (batch 1, one core)", body)


def onnx_parameters(path: Path) -> int:
    """Number of weights stored in an ONNX file (its initializers; int8 scales and zero points included)."""
    import onnx

    return sum(int(np.prod(t.dims)) for t in onnx.load(str(path)).graph.initializer)


def timed(path: Path, rng: np.random.Generator) -> tuple[float, float]:
    """p50/p99 (ms) of one batch-1 call of the policy in `path` on a random observation."""
    policy = OnnxPolicy(path, threads=1)
    x = rng.normal(size=policy.layout.size).astype(np.float32)
    p50, p99 = percentiles(lambda: policy(x))
    print(f"{path.name:40s} p50 {p50:.3f} ms  p99 {p99:.3f} ms")
    return p50, p99


def _standing_clip():
    from omniclone.embodiment import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT
    from omniclone.motion import MotionClip

    n = 20
    return MotionClip(50.0, np.tile([0.0, 0.0, DEFAULT_ROOT_HEIGHT], (n, 1)), np.tile([1.0, 0, 0, 0], (n, 1)), np.tile(DEFAULT_JOINT_POS, (n, 1)))


if __name__ == "__main__":
    main()
