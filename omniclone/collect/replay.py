"""Replay a recorded episode's command stream through the controller in `G1Sim`, and measure how well
the replay reproduces the recorded proprioception.

The simulation starts from the episode's first recorded state (joints, waist orientation, head,
hands; standing on the floor, at rest) and applies one recorded command per 50 Hz tick, exactly as
`omniclone_g1` does (`CommandBuffer` -> controller -> `TargetLimits`). A recorded command takes
effect a few ticks after the observation it is stored with (the observation waits for the next
camera frame), so errors are reported both frame for frame and at the lag that fits best.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from omniclone import rotations as rot
from omniclone.collect.command_buffer import CommandBuffer, HoldPolicy
from omniclone.collect.layout import GROUPS, STATE_DIM, command_from_vector, state_vector
from omniclone.controller.spec import make_controller
from omniclone.runtime.safety import TargetLimits, Targets
from omniclone.runtime.sim_backend import FirstOrderHands
from omniclone.embodiment.actuation import actuation_of
from omniclone.embodiment.bodies import FEET
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT
from omniclone.embodiment.kinematics import g1_kinematics
from omniclone.embodiment.timing import POLICY_DT
from omniclone.motion.frame import ReferenceFrame
from omniclone.sim.g1sim import G1Sim, G1SimConfig

MAX_LAG_TICKS = 25


class ReplayError(RuntimeError):
    pass


@dataclass
class ReplayReport:
    episode: int
    frames: int
    controller: str
    lag_ticks: int  # recorded state that fits the replay best: frame k of the replay ~ recorded frame k + lag
    joint_rmse_deg: float
    joint_max_deg: float
    waist_orientation_mean_deg: float
    head_rmse_deg: float
    hand_rmse: float
    joint_rmse_deg_no_lag: float
    replay_fell_at_s: float | None
    recorded_frames_per_s: float

    def as_dict(self) -> dict:
        return asdict(self)


def read_episode(root: str | Path, episode: int) -> tuple[np.ndarray, np.ndarray, float]:
    """(actions (T, 47), states (T, 47), fps) of one episode, read from its parquet file(s)."""
    from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata

    root = Path(root)
    if not (root / "meta" / "info.json").is_file():  # else LeRobot goes looking for it on the Hub
        raise ReplayError(f"{root}: not a LeRobot dataset ({'no meta/info.json' if root.is_dir() else 'no such directory'})")
    meta = LeRobotDatasetMetadata("local/replay", root=root)
    if not 0 <= episode < meta.total_episodes:
        raise ReplayError(f"{root}: episode {episode} does not exist (the dataset has {meta.total_episodes})")
    for key in ("action", "observation.state"):
        if tuple(meta.features.get(key, {}).get("shape", ())) != (STATE_DIM,):
            raise ReplayError(f"{root}: feature {key!r} is not the omniclone_g1 layout ({STATE_DIM} values)")
    path = root / meta.get_data_file_path(episode)
    table = pq.read_table(path, columns=["episode_index", "frame_index", "action", "observation.state"])
    rows = table["episode_index"].to_numpy() == episode
    order = np.argsort(table["frame_index"].to_numpy()[rows])
    actions = np.stack(table["action"].to_numpy(zero_copy_only=False)[rows])[order].astype(np.float64)
    states = np.stack(table["observation.state"].to_numpy(zero_copy_only=False)[rows])[order].astype(np.float64)
    return actions, states, float(meta.fps)


def standing_root_height(joint_pos: np.ndarray, root_quat: np.ndarray) -> float:
    """Pelvis height that puts the lower foot where it is in the default standing pose."""
    kin = g1_kinematics()
    origin = np.zeros((1, 3))
    default_feet, _ = kin.fk(np.array([[0, 0, DEFAULT_ROOT_HEIGHT]]), np.array([[1.0, 0, 0, 0]]), DEFAULT_JOINT_POS[None], FEET)
    feet, _ = kin.fk(origin, root_quat[None], joint_pos[None], FEET)
    return float(default_feet[0, :, 2].min() - feet[0, :, 2].min())


def replay_episode(root: str | Path, episode: int, *, controller: str = "auto", checkpoint: str | None = None,
                   video: str | Path | None = None, progress=None) -> ReplayReport:
    actions, states, fps = read_episode(root, episode)
    if abs(fps * POLICY_DT - 1.0) > 1e-6:
        raise ReplayError(f"{root}: recorded at {fps:g} fps; omniclone_g1 replays at {1 / POLICY_DT:g} Hz only")
    name, ctrl = make_controller(controller, checkpoint, where="--")
    j0, j1 = GROUPS["left_leg"][0], GROUPS["right_arm"][1]
    h0, h1 = GROUPS["left_hand"][0], GROUPS["right_hand"][1]
    w0, w1 = GROUPS["waist_orientation"]
    d0, d1 = GROUPS["head"]
    first = states[0]
    quat = rot.quat_normalize(first[w0:w1])
    sim = G1Sim(G1SimConfig(actuation=actuation_of(ctrl)))  # the controller's PD gains, default pose, dt
    frame = ReferenceFrame(
        time=0.0,
        root_pos=np.array([0.0, 0.0, standing_root_height(first[j0:j1], quat)]),
        root_quat=quat,
        joint_pos=first[j0:j1].copy(),
        joint_vel=np.zeros(29),
        root_lin_vel=np.zeros(3),
        root_ang_vel=np.zeros(3),
    )
    state = sim.reset(frame, head=first[d0:d1])
    hands = FirstOrderHands(0.1)
    hands.pos = first[h0:h1].copy()
    commands = CommandBuffer(HoldPolicy(timeout_s=np.inf, hold_blend_s=0.0, engage_blend_s=0.0))
    limits = TargetLimits(actuation=actuation_of(ctrl))
    writer = None
    if video is not None:
        from omniclone.embodiment import head as H
        from omniclone.sim.video import VideoWriter

        writer = VideoWriter(video, fps / 2)
    replayed = np.empty_like(states)
    fell_at = None
    try:
        for k in range(len(actions)):
            replayed[k] = state_vector(state.joint_pos, hands.pos, state.root_quat, state.head_pos)
            if fell_at is None and sim.fallen():
                fell_at = k / fps
            commands.push(command_from_vector(actions[k]), state.time)
            cmd, ref = commands.reference_at(state.time, POLICY_DT, state)
            window = [ref] * (ctrl.horizon + 1)
            if k == 0:
                ctrl.reset(state, window)
            act = ctrl.act(state, window)
            head = act.head_targets if act.head_targets is not None else cmd.head_pos
            hand = act.hand_targets if act.hand_targets is not None else cmd.hand_pos
            targets, _ = limits.apply(Targets(act.joint_targets, np.asarray(head, float), np.asarray(hand, float)), state.joint_pos, state.joint_vel)
            sim.step(targets.joints, targets.head)
            hands.step(targets.hands, POLICY_DT)
            state = sim.state()
            if writer is not None and k % 2 == 0:
                writer.write(sim.render(H.TRACKING_CAMERA_NAME, 480, 640))
            if progress:
                progress(k + 1, len(actions))
    finally:
        if writer is not None:
            writer.close()
        sim.close()

    def joint_err(lag: int) -> np.ndarray:
        n = len(states) - lag
        return replayed[:n, j0:j1] - states[lag:, j0:j1]

    lags = range(0, min(MAX_LAG_TICKS, len(states) - 2) + 1)
    rmse = [float(np.sqrt(np.mean(joint_err(lag) ** 2))) for lag in lags]
    lag = int(np.argmin(rmse))
    n = len(states) - lag
    err = joint_err(lag)
    waist = rot.quat_error_angle(rot.quat_normalize(replayed[:n, w0:w1]), rot.quat_normalize(states[lag:, w0:w1]))
    head = replayed[:n, d0:d1] - states[lag:, d0:d1]
    hand = replayed[:n, h0:h1] - states[lag:, h0:h1]
    return ReplayReport(
        episode=episode,
        frames=len(actions),
        controller=name,
        lag_ticks=lag,
        joint_rmse_deg=float(np.degrees(rmse[lag])),
        joint_max_deg=float(np.degrees(np.max(np.abs(err)))),
        waist_orientation_mean_deg=float(np.degrees(np.mean(waist))),
        head_rmse_deg=float(np.degrees(np.sqrt(np.mean(head**2)))),
        hand_rmse=float(np.sqrt(np.mean(hand**2))),
        joint_rmse_deg_no_lag=float(np.degrees(rmse[0])),
        replay_fell_at_s=fell_at,
        recorded_frames_per_s=fps,
    )
