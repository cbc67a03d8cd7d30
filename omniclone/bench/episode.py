"""One OmniBench episode: a policy tracks a clip in its simulation from the clip's first frame."""

from __future__ import annotations

import time

from omniclone.bench.metrics import EpisodeResult, EpisodeScorer, frame_errors
from omniclone.bench.policies import PolicyRuntime
from omniclone.embodiment.timing import POLICY_HZ
from omniclone.motion.clip import MotionClip


def run_episode(runtime: PolicyRuntime, clip: MotionClip, *, policy: str, clip_id: str, stratum: str) -> EpisodeResult:
    """Reset to frame 0 (pose and velocities), then one policy step per reference frame at 50 Hz.

    After step k the robot is at time (k+1) / 50 s and is scored against reference frame k+1.
    A controller sees reference[0] = frame k (now) and its `horizon` frames ahead (the last frame
    repeats past the end). The kinematic oracle places the robot on frame k+1 instead of stepping.
    """
    start = time.perf_counter()
    ref = clip.resample(POLICY_HZ)
    n = ref.num_frames
    frames = [ref.frame(i) for i in range(n)]
    sim = runtime.sim
    state = sim.reset(frames[0])
    controller = runtime.controller
    horizon = 0 if controller is None else int(getattr(controller, "horizon", 0))
    window = lambda k: [frames[min(k + i, n - 1)] for i in range(horizon + 1)]  # noqa: E731
    if controller is not None:
        controller.reset(state, window(0))
    scorer = EpisodeScorer()
    for k in range(n - 1):
        if controller is None:
            state = sim.reset(frames[k + 1])
        else:
            action = controller.act(state, window(k))
            sim.step(action.joint_targets, action.head_targets)
            state = sim.state()
        target = frames[k + 1]
        errors = frame_errors(
            state.body_pos, state.body_lin_vel, state.root_pos, state.root_quat,
            target.body_pos, target.body_lin_vel, target.root_pos, target.root_quat,
        )
        if not scorer.add(k + 1, errors):
            break
    return scorer.result(policy, clip_id, stratum, n, time.perf_counter() - start)


def track_clip(controller, clip: MotionClip, *, seconds: float | None = None, start_frame: int = 0, name: str = "policy") -> EpisodeResult:
    """One quick OmniBench-scored episode of `controller` on `clip` (at 50 Hz) from `start_frame`, for
    `seconds` (default: to the end), in G1Sim with mjlab's G1 body — the check a training run ends with."""
    from omniclone.bench.policies import bench_sim
    from omniclone.embodiment.actuation import actuation_of

    ref = clip.resample(POLICY_HZ)
    stop = ref.num_frames if seconds is None else min(ref.num_frames, start_frame + int(round(seconds * POLICY_HZ)) + 1)
    if not 0 <= start_frame < stop - 1:
        raise ValueError(f"track_clip: start frame {start_frame} leaves nothing to track in a {ref.num_frames}-frame clip")
    runtime = PolicyRuntime(bench_sim(actuation=actuation_of(controller)), controller)
    try:
        return run_episode(runtime, ref[start_frame:stop], policy=name, clip_id=clip.name or "clip", stratum="-")
    finally:
        runtime.sim.close()
