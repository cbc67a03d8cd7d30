"""Quality of retargeted motions on every BVH available, per clip, and the subject-agnostic measurement.

Goals (retargeting issue), per clip: lowest foot point never more than 1 cm below the floor; mean
horizontal speed of stance sole points < 0.05 m/s (stance: a sole sphere within 1 cm of the floor);
largest joint change between consecutive 30 Hz frames < 0.3 rad; no joint outside its limits.
Clips: ../shared/data/bvh/*.bvh, plus Debian assimp-testmodels' BVH files when installed. Each clip is
retargeted with the default joint speed bound and again without it (motor limits only), to show what
the bound does where the human moves faster than it.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import dataclasses  # noqa: E402

import numpy as np  # noqa: E402

from _report import shared_data, verdict, write_section  # noqa: E402
from omniclone.demo.config import ASSIMP_BVH_DIR  # noqa: E402
from omniclone.embodiment import TRACKED_BODY_INDICES  # noqa: E402
from omniclone.retarget import OFFLINE_CONFIG, load_human_motion, motion_quality, retarget  # noqa: E402
from omniclone.retarget.skeleton import KP  # noqa: E402

def bvh_files() -> list[Path]:
    files = []
    data = shared_data()
    if data is not None:
        files += sorted((data / "bvh").glob("*.bvh"))
    if ASSIMP_BVH_DIR.is_dir():
        known = {f.name for f in files}
        files += [f for f in sorted(ASSIMP_BVH_DIR.rglob("*.bvh")) if f.name not in known]
    return files


def human_largest_elbow_step(human, fps=30.0) -> float:
    """The human's own largest elbow-flexion change between consecutive 30 Hz frames (rad), for context."""
    k = human.resample(fps).keypoints()
    worst = 0.0
    for s in ("left", "right"):
        a = k[:, KP[f"{s}_shoulder"]] - k[:, KP[f"{s}_elbow"]]
        b = k[:, KP[f"{s}_wrist"]] - k[:, KP[f"{s}_elbow"]]
        cos = np.sum(a * b, -1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
        worst = max(worst, float(np.abs(np.diff(np.arccos(np.clip(cos, -1, 1)))).max()))
    return worst


def subject_agnostic(path: Path) -> tuple[tuple[float, float], tuple[float, float]]:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "retarget"))
    from operators import operator  # the tests' builder of operators of other sizes

    from omniclone.retarget.bvh import Bvh, read_bvh

    bvh = read_bvh(path)
    bvh = Bvh(bvh.path, bvh.joints, bvh.frame_time, bvh.motion[: int(10 * bvh.fps)], bvh.header_frames)
    small, tall = operator(bvh, 1.47, 0.96), operator(bvh, 1.94, 1.04)
    out = []
    for cal in (0, None):
        a, b = retarget(small, calibrate_on=cal).clip, retarget(tall, calibrate_on=cal).clip
        d = np.linalg.norm(a.body_pos[:, TRACKED_BODY_INDICES] - b.body_pos[:, TRACKED_BODY_INDICES], axis=-1)
        out.append((float(d.mean()), float(d.max())))
    return out[0], out[1]


def wrist_and_ankle_error(result) -> tuple[float, float]:
    err = result.end_effector_error()
    wrist = float(np.mean([err[f"{s}_wrist_yaw_link"]["mean"] for s in ("left", "right")]))
    ankle = float(np.mean([err[f"{s}_ankle_roll_link"]["mean"] for s in ("left", "right")]))
    return wrist, ankle


def share_at_bound(clip, bound: float) -> float:
    """Share of 50 Hz frame steps in which some joint moves at the speed bound."""
    speed = np.abs(np.diff(clip.joint_pos, axis=0)) * clip.fps
    return float(np.mean((speed >= bound * (1 - 1e-6)).any(axis=1)))


def main() -> None:
    files = bvh_files()
    if not files:
        print("no BVH files (../shared/data absent, assimp-testmodels not installed); skipping")
        sys.exit(0)
    bound = OFFLINE_CONFIG.max_joint_speed
    unbounded = dataclasses.replace(OFFLINE_CONFIG, max_joint_speed=None)
    rows = []
    for path in files:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            human = load_human_motion(path)
        t = time.perf_counter()
        result = retarget(human, fps=50.0)
        elapsed = time.perf_counter() - t
        free = retarget(human, fps=50.0, config=unbounded)
        q, q_free = motion_quality(result.clip), motion_quality(free.clip)
        wrist, ankle = wrist_and_ankle_error(result)
        wrist_free, _ = wrist_and_ankle_error(free)
        human_step = human_largest_elbow_step(human[human.leading_reference_frames():])
        at_bound = share_at_bound(result.clip, bound)
        rows.append((path.name, human, result, q, q_free, wrist, ankle, wrist_free, human_step, at_bound, elapsed))
        print(f"{path.name}: {human.skeleton.name}, {result.clip.num_frames} frames ({elapsed:.1f} s); lowest foot {q.lowest_foot_point * 100:+.2f} cm, "
              f"stance speed {q.stance_foot_speed:.3f} m/s, largest 30 Hz step {q.largest_joint_step:.3f} rad ({q.largest_step_joint}; "
              f"without the bound {q_free.largest_joint_step:.3f} rad, {q_free.largest_step_joint}; human elbow {human_step:.2f}), "
              f"outside limits {q.joints_outside_limits}; wrist err {wrist * 1000:.1f} mm (without the bound {wrist_free * 1000:.1f}), "
              f"ankle {ankle * 1000:.1f} mm; {at_bound * 100:.1f} % of steps at the bound")
    cal, uncal = subject_agnostic(files[0])
    print(f"subject-agnostic ({files[0].name}, 10 s): calibrated mean {cal[0] * 100:.2f} cm max {cal[1] * 100:.2f} cm; "
          f"uncalibrated mean {uncal[0] * 100:.1f} cm max {uncal[1] * 100:.1f} cm")
    table = [
        "| clip | rig | frames (50 Hz) | lowest foot point (goal > -1 cm) | stance sole speed (goal < 0.05 m/s) | largest joint step at 30 Hz (goal < 0.3 rad) | joint-frames outside limits (goal 0) | wrist / ankle mean error to the scaled human |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    bound_table = [
        f"| clip | largest 30 Hz step with the {bound:g} rad/s bound | without it (motor limits only) | human's own largest elbow step at 30 Hz | 50 Hz steps with a joint at the bound | wrist mean error with / without the bound |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, human, result, q, q_free, wrist, ankle, wrist_free, human_step, at_bound, _ in rows:
        table.append(
            f"| {name} | {human.skeleton.name} | {result.clip.num_frames} | {q.lowest_foot_point * 100:+.2f} cm {verdict(q.lowest_foot_point, -0.01)} "
            f"| {q.stance_foot_speed:.3f} m/s {verdict(q.stance_foot_speed, 0.05, higher_is_better=False)} "
            f"| {q.largest_joint_step:.2f} rad ({q.largest_step_joint}) {verdict(q.largest_joint_step, 0.3, higher_is_better=False)} "
            f"| {q.joints_outside_limits} {verdict(-q.joints_outside_limits, 0)} | {wrist * 1000:.0f} / {ankle * 1000:.0f} mm |"
        )
        bound_table.append(
            f"| {name} | {q.largest_joint_step:.2f} rad ({q.largest_step_joint}) | {q_free.largest_joint_step:.2f} rad ({q_free.largest_step_joint}) "
            f"| {human_step:.2f} rad | {at_bound * 100:.1f} % | {wrist * 1000:.0f} / {wrist_free * 1000:.0f} mm |"
        )
    body = "\n".join(
        [
            "Offline `retarget` (6 IK iterations per frame, default `RetargetConfig`) of every BVH available, whole clips, 50 Hz "
            "output; a leading T-pose reference frame (CMU) calibrates but is left out. Stance: a sole sphere within 1 cm of the "
            "floor, judged on the robot motion alone; its horizontal speed is the sliding figure.",
            "",
            *table,
            "",
            f"Joint speed bound (`RetargetConfig.max_joint_speed`, `--max-joint-speed`; {bound:g} rad/s = {bound / 30:.2f} rad per "
            "30 Hz frame): the same clips retargeted without it show where the human is faster than the robot should be.",
            "",
            *bound_table,
            "",
            "Without the bound the largest steps are the human's own speed: hop push-offs in 01_01 "
            "(the human's ankle flexes up to 0.46 rad per 30 Hz frame there), toe-marker flicks in 01_03 (the toe key point turns "
            "~40 degrees in 40 ms and back while the foot is in the air), punches in Boxing_Toes (elbows up to 0.9 rad per 30 Hz "
            "frame). Foot targets pass through touch-down and lift-off continuously: a planted foot rolls on its toe or heel with "
            "the human's beyond a 0.15 rad flat band, holds its heading, and once lifted turns back to the human's at most "
            "2.5 rad/s faster than the human turns. "
            "For scale, the issue's figures for the best-known open retargeter on LAFAN1: a foot 6 cm below the floor, stance feet "
            "sliding at 0.15-0.19 m/s, a 1.96 rad shoulder jump.",
            "",
            f"Subject-agnostic scaling ({files[0].name}, first 10 s; the same joint rotations performed by operators of 1.47 m with "
            "legs 0.96x and 1.94 m with legs 1.04x as long relative to the body, standing at the same spot): tracked-body positions of the "
            f"two robot motions differ by **{cal[0] * 100:.2f} cm mean, {cal[1] * 100:.2f} cm max** with calibration (bound: < 1 cm mean, "
            f"< 2 cm max), and by **{uncal[0] * 100:.1f} cm mean, {uncal[1] * 100:.1f} cm max** without it (human metres used unscaled).",
        ]
    )
    write_section("retarget_quality", "Retargeting quality per BVH clip (retargeting issue)", body)


if __name__ == "__main__":
    main()
