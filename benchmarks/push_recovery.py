"""Push recovery of the default tracker: a standing reference for 60 s in G1Sim, a push every 5 s, 10 seeds.

Each push adds a 0.5 m/s horizontal velocity to the pelvis in a random direction (10 pushes per
run). A fall is the anchor (torso) more than 0.25 m below the reference's. The default tracker
runs in its own actuation model; TWIST2 (when ../shared/data has it, with and without OmniClone's
drift correction) and the HoldController are measured beside it in the same run.
Goal (tracker issue): no fall in any of the 10 runs.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import math  # noqa: E402

import numpy as np  # noqa: E402

from _report import shared_data, write_section  # noqa: E402
from omniclone.bench.policies import bench_sim  # noqa: E402
from omniclone.controller.base import HoldController  # noqa: E402
from omniclone.controller.tracker import default_tracker  # noqa: E402
from omniclone.embodiment import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT  # noqa: E402
from omniclone.embodiment.actuation import actuation_of  # noqa: E402
from omniclone.embodiment.bodies import ANCHOR_INDEX  # noqa: E402
from omniclone.motion import MotionClip  # noqa: E402

SECONDS = 60.0
PUSH_EVERY_S = 5.0
PUSH_SPEED = 0.5
SEEDS = 10
FALL_M = 0.25


def standing_reference() -> MotionClip:
    n = int(SECONDS * 50) + 1
    return MotionClip(50.0, np.tile([0.0, 0.0, DEFAULT_ROOT_HEIGHT], (n, 1)), np.tile([1.0, 0, 0, 0], (n, 1)), np.tile(DEFAULT_JOINT_POS, (n, 1)), name="stand")


def run(make_controller, seed: int, clip: MotionClip) -> tuple[bool, float, float]:
    """(fell, seconds up, largest horizontal drift in m) of one 60 s pushed run."""
    rng = np.random.default_rng(seed)
    controller = make_controller()
    sim = bench_sim(actuation=actuation_of(controller))
    frames = [clip.frame(i) for i in range(clip.num_frames)]
    state = sim.reset(frames[0])
    horizon = int(getattr(controller, "horizon", 0))
    controller.reset(state, frames[: horizon + 1])
    every = int(PUSH_EVERY_S * 50)
    drift = 0.0
    for k in range(clip.num_frames - 1):
        if k > 0 and k % every == 0:
            angle = rng.uniform(0, 2 * math.pi)
            sim.data.qvel[0] += PUSH_SPEED * math.cos(angle)
            sim.data.qvel[1] += PUSH_SPEED * math.sin(angle)
        action = controller.act(state, [frames[min(k + i, clip.num_frames - 1)] for i in range(horizon + 1)])
        sim.step(action.joint_targets)
        state = sim.state()
        drift = max(drift, float(np.linalg.norm(state.root_pos[:2])))
        if abs(state.body_pos[ANCHOR_INDEX, 2] - frames[k + 1].body_pos[ANCHOR_INDEX, 2]) > FALL_M:
            return True, (k + 1) / 50.0, drift
    return False, SECONDS, drift


def main() -> None:
    clip = standing_reference()
    policies = {"default": default_tracker, "hold": HoldController}
    data = shared_data()
    twist2 = data / "baselines" / "twist2_1017_20k.onnx" if data else None
    if twist2 is not None and twist2.is_file():
        from omniclone.controller.twist2 import Twist2Controller

        policies["twist2"] = lambda: Twist2Controller(twist2)
        policies["twist2 + drift correction 3/s"] = lambda: Twist2Controller(twist2, drift_correction=3.0)
    rows = []
    for name, make in policies.items():
        results = [run(make, seed, clip) for seed in range(SEEDS)]
        falls = sum(f for f, _, _ in results)
        up = np.mean([s for _, s, _ in results])
        drift = max(d for _, _, d in results)
        print(f"{name}: {falls} falls in {SEEDS} runs, mean {up:.1f} s up, largest drift {drift:.2f} m", flush=True)
        verdict = ("met" if falls == 0 else "**missed**") if name == "default" else "-"
        rows.append(f"| {name} | {falls} / {SEEDS} | {up:.1f} | {drift:.2f} | {verdict} |")
    body = (
        "| policy | runs with a fall | mean seconds up (of 60) | largest pelvis drift from the start (m) | goal: no fall (default) |\n"
        "|---|---:|---:|---:|---|\n" + "\n".join(rows)
        + f"\n\nStanding reference (the default pose) for {SECONDS:.0f} s in G1Sim, each policy in its own actuation model; a "
        f"{PUSH_SPEED} m/s horizontal pelvis velocity impulse in a random direction every {PUSH_EVERY_S:.0f} s (10 pushes), seeds 0-{SEEDS - 1}. "
        f"Fall: torso more than {FALL_M} m below the reference's."
    )
    write_section("push_recovery", "Push recovery of the default tracker (standing, 10 pushes of 0.5 m/s, 10 seeds)", body)


if __name__ == "__main__":
    main()
