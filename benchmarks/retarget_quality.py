"""Quality of retargeted motions on every BVH available, per clip, and the subject-agnostic measurement.

Goals, per clip (retargeting issue): lowest foot point never more than 1 cm below the floor; mean horizontal
speed of stance sole points < 0.05 m/s (stance: a sole sphere within 1 cm of the floor); no joint outside its
limits. Fast, varied mocap (issue: no phantom squats, no root jumps, no long joint lag): the robot pelvis never
more than 0.15 m below the scaled human's while both human feet are down; root steps faster than 2 m/s between
30 Hz frames no more than the human hips' own plus 2; some joint at its speed bound in < 5 % of the frames.
Clips: ../shared/data/bvh/*.bvh, Debian assimp-testmodels' BVH files when installed, the synthetic fast motions
on the LAFAN1 rig (tests/retarget/synthetic_lafan1.py), and real LAFAN1 BVH files from the folder named by
OMNICLONE_LAFAN1_BVH when set (not redistributable: never committed). Each clip is retargeted with the default
per-joint speed bounds (the motors' velocity limits) and again with the former global 8.5 rad/s bound. GMR's output
for the LAFAN1 files (benchmarks/gmr_export.py, run in GMR's own environment) is judged beside ours when
OMNICLONE_GMR_OUTPUT names its folder.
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
from omniclone.motion.clip import MotionClip  # noqa: E402
from omniclone.retarget import OFFLINE_CONFIG, follow_quality, load_human_motion, motion_quality, retarget  # noqa: E402
from omniclone.retarget.quality import speed_outliers  # noqa: E402
from omniclone.retarget.skeleton import KP  # noqa: E402

TESTS = Path(__file__).resolve().parents[1] / "tests" / "retarget"
FORMER_BOUND = 8.5  # rad/s, the global joint speed bound before per-joint bounds

def bvh_files() -> list[Path]:
    files = []
    data = shared_data()
    if data is not None:
        files += sorted((data / "bvh").glob("*.bvh"))
    if ASSIMP_BVH_DIR.is_dir():
        known = {f.name for f in files}
        files += [f for f in sorted(ASSIMP_BVH_DIR.rglob("*.bvh")) if f.name not in known]
    lafan = os.environ.get("OMNICLONE_LAFAN1_BVH")
    if lafan:
        files += sorted(Path(lafan).glob("*.bvh"))
    return files


def motions() -> list[tuple[str, object]]:
    """(label, HumanMotion) of every BVH file, then the synthetic LAFAN1-rig fast motions."""
    out = []
    for path in bvh_files():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out.append((path.name, load_human_motion(path)))
    sys.path.insert(0, str(TESTS))
    from synthetic_lafan1 import CASES, synthetic_motion

    out += [(f"synthetic {name}", synthetic_motion(name)) for name in CASES]
    return out


def gmr_quality(human, result) -> dict | None:
    """GMR's retargeting of the same file (OMNICLONE_GMR_OUTPUT/<name>.npz from gmr_export.py) through the same checks:
    its pelvis against our scaled human's pelvis height (`result.targets`), where both human feet are down."""
    folder = os.environ.get("OMNICLONE_GMR_OUTPUT")
    path = Path(folder) / f"{Path(human.source).stem}.npz" if folder else None
    if path is None or not path.is_file():
        return None
    data = np.load(path)
    qpos, fps = data["qpos"], float(data["fps"])
    clip = MotionClip(fps=fps, root_pos=qpos[:, :3], root_quat=qpos[:, 3:7], joint_pos=qpos[:, 7:], name=human.name, source="gmr")
    t, ours = np.arange(clip.num_frames) / fps, np.arange(result.clip.num_frames) / result.clip.fps
    target = np.interp(t, ours, result.targets["pelvis"][:, 2])
    down = np.interp(t, ours, result.contact.min(axis=1)) > 0.5
    sunk = (target - clip.root_pos[:, 2])[down]
    steps = np.linalg.norm(np.diff(clip.root_pos, axis=0), axis=1)
    return {
        "quality": motion_quality(clip),
        "root_outliers": speed_outliers(clip.root_pos, fps),
        "largest_root_step": float(steps.max()),
        "pelvis_sunk": float(sunk.max()) if sunk.size else 0.0,
        "pelvis_sunk_frames": int((sunk > 0.15).sum()),
        "pelvis_height_error": float(np.abs(target - clip.root_pos[:, 2]).mean()),
        "root_path": float(np.linalg.norm(np.diff(clip.root_pos[:, :2], axis=0), axis=1).sum()),
        "frames_per_s": clip.num_frames / float(data["frame_seconds"].sum()),
        "frames": clip.num_frames,
    }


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
    sys.path.insert(0, str(TESTS))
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


def main() -> None:
    clips = motions()
    if not bvh_files():
        print("no BVH files (../shared/data absent, assimp-testmodels not installed): synthetic clips only")
    former = dataclasses.replace(OFFLINE_CONFIG, max_joint_speed=FORMER_BOUND)
    load = os.getloadavg()[0]
    rows, gmr_rows = [], []
    for name, human in clips:
        t = time.thread_time()
        result = retarget(human, fps=50.0)
        elapsed = time.thread_time() - t
        old = retarget(human, fps=50.0, config=former)
        q, q_old = motion_quality(result.clip), motion_quality(old.clip)
        f, f_old = follow_quality(result), follow_quality(old)
        wrist, ankle = wrist_and_ankle_error(result)
        wrist_old, _ = wrist_and_ankle_error(old)
        human_step = human_largest_elbow_step(human[human.leading_reference_frames():])
        fps = result.clip.num_frames / elapsed
        rows.append((name, human, result, q, q_old, f, f_old, wrist, ankle, wrist_old, human_step, fps))
        gmr = gmr_quality(human, result)
        if gmr is not None:
            gmr_rows.append((name, gmr, f))
            g = gmr["quality"]
            print(f"{name} GMR: {gmr['frames']} frames ({gmr['frames_per_s']:.0f} frames/s wall); lowest foot {g.lowest_foot_point * 100:+.2f} cm, "
                  f"stance speed {g.stance_foot_speed:.3f} m/s, outside limits {g.joints_outside_limits}; root steps > 2 m/s {gmr['root_outliers']}, "
                  f"pelvis below our scaled human's {gmr['pelvis_sunk'] * 100:.1f} cm; root path {gmr['root_path']:.1f} m")
        print(f"{name}: {human.skeleton.name}, {result.clip.num_frames} frames ({fps:.0f} frames/s CPU); lowest foot {q.lowest_foot_point * 100:+.2f} cm, "
              f"stance speed {q.stance_foot_speed:.3f} m/s, largest 30 Hz step {q.largest_joint_step:.3f} rad ({q.largest_step_joint}; human elbow "
              f"{human_step:.2f}), outside limits {q.joints_outside_limits}; wrist err {wrist * 1000:.1f} mm, ankle {ankle * 1000:.1f} mm; "
              f"root steps > 2 m/s {f.root_outliers} (human hips {f.human_hip_outliers}), pelvis below the scaled human's {f.pelvis_sunk * 100:.1f} cm "
              f"(mean height error {f.pelvis_height_error * 100:.1f} cm), bound active {f.bound_active_fraction * 100:.1f} % "
              f"(former 8.5 rad/s bound: {f_old.bound_active_fraction * 100:.1f} %); root path {f.root_path:.1f} m, human hips {f.human_hip_path:.1f} m")
    first = bvh_files()[0] if bvh_files() else None
    agnostic = subject_agnostic(first) if first is not None else None
    if agnostic is not None:
        cal, uncal = agnostic
        print(f"subject-agnostic ({first.name}, 10 s): calibrated mean {cal[0] * 100:.2f} cm max {cal[1] * 100:.2f} cm; "
              f"uncalibrated mean {uncal[0] * 100:.1f} cm max {uncal[1] * 100:.1f} cm")
    table = [
        "| clip | rig | frames (50 Hz) | lowest foot point (goal > -1 cm) | stance sole speed (goal < 0.05 m/s) | largest joint step at 30 Hz | human's largest elbow step at 30 Hz | joint-frames outside limits (goal 0) | wrist / ankle mean error to the scaled human | offline frames/s (CPU) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    follow = [
        "| clip | root steps > 2 m/s at 30 Hz: robot / human hips (goal <= human + 2) | largest root step (30 Hz) | deepest pelvis below the scaled human's, both feet down (goal < 15 cm) | mean pelvis height error | frames with a joint at its bound (goal < 5 %) | the same with the former 8.5 rad/s bound | wrist error, former bound | root path / human hip path |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, human, result, q, q_old, f, f_old, wrist, ankle, wrist_old, human_step, fps in rows:
        table.append(
            f"| {name} | {human.skeleton.name} | {result.clip.num_frames} | {q.lowest_foot_point * 100:+.2f} cm {verdict(q.lowest_foot_point, -0.01)} "
            f"| {q.stance_foot_speed:.3f} m/s {verdict(q.stance_foot_speed, 0.05, higher_is_better=False)} "
            f"| {q.largest_joint_step:.2f} rad ({q.largest_step_joint}) | {human_step:.2f} rad "
            f"| {q.joints_outside_limits} {verdict(-q.joints_outside_limits, 0)} | {wrist * 1000:.0f} / {ankle * 1000:.0f} mm | {fps:,.0f} |"
        )
        follow.append(
            f"| {name} | {f.root_outliers} / {f.human_hip_outliers} {verdict(f.human_hip_outliers + 2 - f.root_outliers, 0)} "
            f"| {f.largest_root_step * 100:.1f} cm | {max(f.pelvis_sunk, 0.0) * 100:.1f} cm {verdict(f.pelvis_sunk, 0.15, higher_is_better=False)} "
            f"| {f.pelvis_height_error * 100:.1f} cm | {f.bound_active_fraction * 100:.1f} % {verdict(f.bound_active_fraction, 0.05, higher_is_better=False)} "
            f"| {f_old.bound_active_fraction * 100:.1f} % | {wrist_old * 1000:.0f} mm | {f.root_path:.1f} / {f.human_hip_path:.1f} m |"
        )
    for name, gmr, f in gmr_rows:
        g = gmr["quality"]
        table.append(
            f"| {name} (GMR) | lafan1 | {gmr['frames']} (30 Hz) | {g.lowest_foot_point * 100:+.2f} cm {verdict(g.lowest_foot_point, -0.01)} "
            f"| {g.stance_foot_speed:.3f} m/s {verdict(g.stance_foot_speed, 0.05, higher_is_better=False)} "
            f"| {g.largest_joint_step:.2f} rad ({g.largest_step_joint}) | | {g.joints_outside_limits} {verdict(-g.joints_outside_limits, 0)} | | {gmr['frames_per_s']:,.0f} (wall) |"
        )
        follow.append(
            f"| {name} (GMR) | {gmr['root_outliers']} / {f.human_hip_outliers} {verdict(f.human_hip_outliers + 2 - gmr['root_outliers'], 0)} "
            f"| {gmr['largest_root_step'] * 100:.1f} cm | {max(gmr['pelvis_sunk'], 0.0) * 100:.1f} cm {verdict(gmr['pelvis_sunk'], 0.15, higher_is_better=False)} "
            f"| {gmr['pelvis_height_error'] * 100:.1f} cm | | | | {gmr['root_path']:.1f} / {f.human_hip_path:.1f} m |"
        )
    lafan = [name for name, human in clips if human.skeleton.name == "lafan1" and not name.startswith("synthetic")]
    lafan_note = (f"here: {', '.join(lafan)}, public excerpts of LAFAN1 clips, {sum(h.num_frames for n, h in clips if n in lafan)} "
                  "frames at 30 Hz in all" if lafan else "none on this machine")
    body = [
        f"Offline `retarget` ({OFFLINE_CONFIG.iterations} extrapolated IK iterations per frame, default `RetargetConfig`) of every clip "
        "available, whole clips, 50 Hz output; a leading T-pose reference frame (CMU) calibrates but is left out. Stance: a sole "
        "sphere within 1 cm of the floor, judged on the robot motion alone; its horizontal speed is the sliding figure. "
        "'synthetic' clips are the fast motions of `tests/retarget/synthetic_lafan1.py` on the LAFAN1 rig (30 fps, cm, y up); "
        f"real LAFAN1 files are included when OMNICLONE_LAFAN1_BVH names a folder of them ({lafan_note}). The machine "
        f"is shared with other agents' work: frames/s are CPU time of one thread, under that load (load average "
        f"{max(load, os.getloadavg()[0]):.1f} on {os.cpu_count()} cores; benchmarks/retarget_streaming.py measures speed on one pinned core).",
        "",
        *table,
        "",
        "Following the human (`follow_quality`): root steps between 30 Hz frames faster than 2 m/s, against the human's own "
        "mid-hip (unscaled); the robot pelvis against the scaled human's (`targets['pelvis']`) in frames where both human feet "
        "are down (contact weight > 0.5); the share of frames in which some joint moves at its speed bound (default: each "
        "joint's motor velocity limit, 20-37 rad/s), and the same with the former global 8.5 rad/s bound.",
        "",
        *follow,
        "",
        "The root travels less than the human's hips by design: the scaled human's root travel and height changes are "
        "multiplied by the leg-length ratio (G1 legs / human legs, ~0.7 for an adult), so strides fit the robot's legs and "
        "planted feet do not slide (GMR scales every LAFAN1 actor's root by one factor, 0.9 x 1.75 m / 1.8 m = 0.875, for "
        "longer strides than the G1's legs take at the human's joint angles, and its stance soles slide faster). Largest joint steps are the human's own speed (hop push-offs in 01_01, toe-marker flicks "
        "in 01_03, punches in Boxing_Toes): per-joint bounds at the motors' limits no longer hold them to 0.28 rad per 30 Hz frame.",
    ]
    if agnostic is not None:
        body += [
            "",
            f"Subject-agnostic scaling ({first.name}, first 10 s; the same joint rotations performed by operators of 1.47 m with "
            "legs 0.96x and 1.94 m with legs 1.04x as long relative to the body, standing at the same spot): tracked-body positions of the "
            f"two robot motions differ by **{cal[0] * 100:.2f} cm mean, {cal[1] * 100:.2f} cm max** with calibration (bound: < 1 cm mean, "
            f"< 2 cm max), and by **{uncal[0] * 100:.1f} cm mean, {uncal[1] * 100:.1f} cm max** without it (human metres used unscaled).",
        ]
    body += [
        "",
        ("Rows '(GMR)': GMR (YanjieZe/GMR, the issue's anchor retargeter; not on PyPI, installed beside OmniClone in its own "
         "environment from a checkout) on the same LAFAN1 files through `benchmarks/gmr_export.py`, at the files' 30 Hz; its "
         "pelvis is judged against our scaled human's pelvis height, its frames/s are wall time per `retarget` call."
         if gmr_rows else
         "GMR (YanjieZe/GMR, the issue's anchor retargeter) is compared on LAFAN1 files when OMNICLONE_GMR_OUTPUT names a folder "
         "of `benchmarks/gmr_export.py` output (run in an environment GMR is installed in; it is not on PyPI)."),
    ]
    write_section("retarget_quality", "Retargeting quality per clip (retargeting issues)", "\n".join(body))


if __name__ == "__main__":
    main()
