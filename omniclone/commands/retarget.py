"""`omniclone retarget IN --out OUT.npz`: human motion capture (BVH, joint-position npz) to a G1 MotionClip."""

from __future__ import annotations

import argparse

SKELETON_CHOICES = ("auto", "cmu", "lafan1", "mixamo", "biovision", "canonical")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "retarget",
        help="retarget human motion capture (BVH, joint-position npz) to the G1",
        description="Retarget a human motion to the G1 and write a MotionClip. The operator's size is measured on "
        "one calibration frame (standing) and scaled to the G1's kinematics; feet stay planted and on the floor. "
        "The output format follows the name (.npz OmniClone, .mjlab.npz mjlab training, .csv LAFAN1-G1, .pkl GMR).",
    )
    parser.add_argument("input", help="human motion: .bvh (CMU, LAFAN1, Mixamo, Biovision rigs) or .npz with positions, joint_names, fps")
    parser.add_argument("--out", required=True, help="output motion file, e.g. clip.npz or clip.mjlab.npz")
    parser.add_argument("--skeleton", choices=SKELETON_CHOICES, default="auto", help="rig of the input (default: detected from joint names)")
    parser.add_argument("--fps", type=float, default=50.0, help="output frame rate (default 50, the policy rate)")
    parser.add_argument("--units", default="auto", help="length unit of the input: auto (from bone lengths), m, cm, mm, inch, cmu, or metres per unit")
    parser.add_argument("--up", help="up axis of the input (+y, +z, ...; default: detected from the body)")
    parser.add_argument("--calibration-frame", type=int, default=0, help="frame of the input the operator stands in for calibration (default 0)")
    parser.add_argument("--no-calibration", action="store_true", help="use human metres unscaled (for comparison only)")
    parser.add_argument("--max-joint-speed", type=_speed, metavar="RAD_PER_S",
                        help="fastest any joint may move (rad/s), below the motors' own limits; faster human motion is followed "
                        "at this speed and caught up afterwards (default 'none': each joint bounded by its motor's velocity limit)")
    parser.add_argument("--render", metavar="OUT.mp4", help="also render the retargeted clip to a video")
    parser.set_defaults(handler=_retarget)


_NO_BOUND = "none"


def _speed(value: str) -> float | str:
    if value.strip().lower() in (_NO_BOUND, "off"):
        return _NO_BOUND
    try:
        speed = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a speed in rad/s or 'none', got {value!r}") from None
    if not speed > 0 or speed == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive finite speed in rad/s or 'none', got {value!r}")
    return speed


def _units(value: str):
    try:
        return float(value)
    except ValueError:
        return value


def _retarget(args: argparse.Namespace) -> int:
    import warnings
    from dataclasses import replace

    from tqdm import tqdm

    from omniclone.commands import CommandError
    from omniclone.motion import MotionFormatError, save_motion
    from omniclone.motion.validate import MotionWarning
    from omniclone.retarget import OFFLINE_CONFIG, RetargetInputError, follow_quality, load_human_motion, motion_quality, retarget

    if not args.fps > 0:
        raise CommandError(f"--fps must be positive, got {args.fps}")
    config = OFFLINE_CONFIG
    if args.max_joint_speed is not None:
        config = replace(OFFLINE_CONFIG, max_joint_speed=None if args.max_joint_speed == _NO_BOUND else args.max_joint_speed)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MotionWarning)
        try:
            human = load_human_motion(args.input, skeleton=args.skeleton, units=_units(args.units), up=args.up)
        except (MotionFormatError, ValueError, OSError) as exc:
            raise CommandError(str(exc)) from exc
    for w in caught:
        print(f"warning: {w.message}")
    print(f"{args.input}: {human.skeleton.name} skeleton, {human.num_frames} frames at {human.fps:g} fps, "
          f"units {human.meta.get('units')}, operator about {human.standing_height(args.calibration_frame if args.calibration_frame < human.num_frames else 0):.2f} m")
    speed = config.max_joint_speed
    print(f"joint speed bounds: the motors' velocity limits{'' if config.joint_speed_scale == 1 else f' x {config.joint_speed_scale:g}'}"
          f"{'' if speed is None else f', at most {speed:g} rad/s'}")
    bar = tqdm(unit="frame", desc="retarget")

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    try:
        result = retarget(human, fps=args.fps, calibrate_on=None if args.no_calibration else args.calibration_frame,
                          config=config, progress=progress)
    except (RetargetInputError, ValueError) as exc:
        raise CommandError(str(exc)) from exc
    finally:
        bar.close()
    clip = result.clip
    try:
        path = save_motion(clip, args.out)
    except (ValueError, OSError) as exc:
        raise CommandError(str(exc)) from exc
    q = motion_quality(clip)
    errors = result.end_effector_error()
    ee = ", ".join(f"{link.removesuffix('_link')} {e['mean'] * 1000:.0f}" for link, e in errors.items() if "wrist" in link or "ankle" in link)
    print(f"wrote {path}: {clip.num_frames} frames at {clip.fps:g} fps ({clip.duration:.2f} s)")
    print(f"  lowest foot point {q.lowest_foot_point * 100:+.1f} cm, stance foot speed {q.stance_foot_speed:.3f} m/s, "
          f"largest joint step at 30 Hz {q.largest_joint_step:.2f} rad ({q.largest_step_joint}), joints outside limits {q.joints_outside_limits}")
    print(f"  mean distance to the scaled human (mm): {ee}")
    f = follow_quality(result)
    print(f"  pelvis height error to the scaled human {f.pelvis_height_error * 100:.1f} cm (deepest below it with both feet down "
          f"{f.pelvis_sunk * 100:.1f} cm), root steps faster than {f.outlier_speed:g} m/s: {f.root_outliers} (the human's hips: "
          f"{f.human_hip_outliers}), frames with a joint at its speed bound {f.bound_active_fraction * 100:.1f} %")
    if args.render:
        from omniclone.sim.playback import render_clip

        summary = render_clip(clip, args.render)
        print(f"wrote {summary.path}: {summary.frames} frames at {summary.fps:g} fps")
    return 0
