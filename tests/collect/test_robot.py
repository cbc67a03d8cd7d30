"""The omniclone_g1 robot in-process: 50 Hz control whatever the caller does, safe hold, malformed
actions, and — through LeRobot's own record loop into a LeRobotDataset — images that are the right
blends of a 30 Hz camera at exactly 50 Hz."""

import time

import numpy as np
import lerobot_robot_omniclone  # noqa: F401  (installs crash-safe recording, as lerobot-record does)
import pytest

from omniclone.collect import OmniCloneG1, OmniCloneG1Config, OmniCloneTeleop, OmniCloneTeleopConfig
from omniclone.collect.layout import STATE_NAMES, ActionError, default_command
from omniclone.runtime.synthetic_camera import decode_time, fit_blend
from omniclone.embodiment import DEFAULT_JOINT_POS


@pytest.fixture(scope="module")
def robot():
    r = OmniCloneG1(OmniCloneG1Config(camera="synthetic", command_timeout_s=0.2, hold_blend_s=0.3, engage_blend_s=0.2))
    r.connect()
    yield r
    r.disconnect()


@pytest.mark.realtime
def test_control_runs_at_50hz_whatever_the_caller_does(robot):
    ticks0, sim0, wall0 = robot.loop.stats.ticks, robot.backend.sim.time, time.perf_counter()
    for _ in range(8):  # a caller at ~8 Hz
        robot.send_action(default_command().to_dict())
        time.sleep(0.125)
    wall = time.perf_counter() - wall0
    ticks = robot.loop.stats.ticks - ticks0
    assert ticks == pytest.approx(50 * wall, rel=0.25)
    assert robot.backend.sim.time - sim0 == pytest.approx(0.02 * ticks, abs=0.021)


def test_observation_features_and_values(robot):
    obs = robot.get_observation()
    assert set(obs) == set(STATE_NAMES) | {"head"}
    assert obs["head"].shape == (480, 640, 3) and obs["head"].dtype == np.uint8
    q = np.array([obs[k] for k in ("waist.qw", "waist.qx", "waist.qy", "waist.qz")])
    assert np.linalg.norm(q) == pytest.approx(1.0) and q[0] >= 0
    assert all(np.isfinite(v) for k, v in obs.items() if k != "head")


def test_malformed_action_is_refused_and_the_robot_keeps_going(robot):
    bad = default_command().to_dict()
    bad["left_knee_joint.pos"] = float("nan")
    ticks = robot.loop.stats.ticks
    with pytest.raises(ActionError, match="non-finite"):
        robot.send_action(bad)
    with pytest.raises(ActionError, match="missing"):
        robot.send_action({"left_knee_joint.pos": 0.1})
    time.sleep(0.1)
    assert robot.is_connected and robot.loop.stats.ticks > ticks and robot.loop.stats.errors == 0


def test_safe_hold_when_commands_stop(robot):
    cmd = default_command()
    cmd.joint_pos = DEFAULT_JOINT_POS + 0.2
    holds = robot.commands.holds
    for _ in range(25):
        robot.send_action(cmd.to_dict())
        time.sleep(0.02)
    assert robot.commands.mode == "track"
    time.sleep(0.8)  # > timeout 0.2 s + hold blend 0.3 s
    assert robot.commands.mode == "hold" and robot.commands.holds == holds + 1
    np.testing.assert_allclose(robot.loop.last_command.joint_pos, DEFAULT_JOINT_POS, atol=1e-9)


def test_recorded_images_are_the_right_blends_at_50hz(tmp_path):
    """LeRobot's record loop, the synthetic camera: each video frame decodes to its tick's instant."""
    from lerobot.configs.video import RGBEncoderConfig
    from lerobot.datasets import LeRobotDataset
    from lerobot.processor import make_default_processors
    from lerobot.scripts.lerobot_record import record_loop
    from lerobot.utils.feature_utils import hw_to_dataset_features

    from omniclone.sim.video import read_video_frames

    robot = OmniCloneG1(OmniCloneG1Config(camera="synthetic"))
    teleop = OmniCloneTeleop(OmniCloneTeleopConfig())
    features = {**hw_to_dataset_features(robot.action_features, "action"), **hw_to_dataset_features(robot.observation_features, "observation")}
    dataset = LeRobotDataset.create("test/sync", 50, features, root=tmp_path / "ds", robot_type=robot.name, streaming_encoding=True,
                                    rgb_encoder=RGBEncoderConfig(vcodec="h264", preset="ultrafast", crf=10), encoder_threads=1)
    teleop.connect()
    robot.connect()
    processors = make_default_processors()
    try:
        for _ in range(2):
            record_loop(robot=robot, events={"exit_early": False, "stop_recording": False, "rerecord_episode": False}, fps=50,
                        teleop_action_processor=processors[0], robot_action_processor=processors[1],
                        robot_observation_processor=processors[2], dataset=dataset, teleop=teleop, control_time_s=1.5,
                        single_task="sync check")
            dataset.save_episode()
    finally:
        dataset.finalize()
        robot.disconnect()
        teleop.disconnect()
    indices = np.array([i for i, _ in robot.backend.delivered])
    captures = np.array([t for _, t in robot.backend.delivered])
    stats = robot.stats()
    assert stats["observation_drops"] == 0
    ds = LeRobotDataset("test/sync", root=tmp_path / "ds", video_backend="pyav")
    assert ds.num_episodes == 2
    blends = 0
    for ep in range(2):
        path = tmp_path / "ds" / ds.meta.get_video_file_path(ep, "observation.images.head")
        frames = read_video_frames(path)
        assert len(frames) == ds.meta.episodes[ep]["length"] > 30
        times = [decode_time(frames[0], indices, captures)]
        for image in frames[1:]:
            times.append(decode_time(image, indices, captures, near=times[-1] + 0.02))
        times = np.array(times, dtype=float)
        assert np.all(np.isfinite(times)), "a recorded frame is no blend of two consecutive camera frames"
        np.testing.assert_allclose(np.diff(times), 0.02, atol=1e-3)  # consecutive ticks, exactly 20 ms apart
        np.testing.assert_allclose(times * 50, np.round(times * 50), atol=0.05)  # on the 50 Hz tick grid
        for image, t in zip(frames, times):
            n = min(int(np.searchsorted(captures, t, side="right")) - 1, len(captures) - 2)
            w, _ = fit_blend(image, int(indices[n]), int(indices[n + 1]))
            blends += 0.05 < w < 0.95
    assert blends > 0.5 * ds.num_frames  # interpolated, not the nearest camera frame


def test_rendered_camera_comes_from_the_worker_process_and_a_failed_start_is_reported():
    from omniclone.runtime.sim_backend import SimBackend

    import os

    backend = SimBackend(camera="render", height=96, width=128, camera_priority=9)
    backend.connect()
    try:
        # the worker renders at normal priority, whatever the camera thread's real-time priority
        assert backend.render_pid is not None and os.sched_getscheduler(backend.render_pid) == os.SCHED_OTHER
        deadline = time.monotonic() + 20
        while backend.frames < 1 and time.monotonic() < deadline:  # the capture at t = 0
            time.sleep(0.05)
        frame = backend.camera.latest()
        assert frame is not None and frame.image.shape == (96, 128, 3) and frame.image.std() > 5
        expected = backend.sim.render(height=96, width=128)  # the robot has not moved since connect
        np.testing.assert_array_equal(frame.image, expected)
    finally:
        backend.disconnect()
    with pytest.raises(RuntimeError, match=r"head camera failed to start \(render process: height and width must be positive, got 0x128\)"):
        SimBackend(camera="render", height=0, width=128).connect()


def test_sim_backend_stats_count_the_falls_of_the_pelvis():
    from omniclone.runtime.safety import Targets
    from omniclone.runtime.sim_backend import SimBackend
    from omniclone.sim.g1sim import FALL_HEIGHT_M
    from omniclone.embodiment.hands import HAND_DEFAULT

    backend = SimBackend(camera="none")
    backend.connect()
    try:
        stand = Targets(joints=DEFAULT_JOINT_POS.copy(), head=None, hands=HAND_DEFAULT)
        for _ in range(50):  # 1 s of PD on the standing pose: the robot stays up
            backend.write_targets(stand)
        standing = backend.stats()
        assert standing["falls"] == 0 and standing["pelvis_height_min_m"] > 0.6
        limp = Targets(joints=DEFAULT_JOINT_POS.copy(), head=None, hands=HAND_DEFAULT)
        limp.joints[[3, 9]] = 2.8  # both knees folded: the robot drops onto the floor
        for _ in range(100):
            backend.write_targets(limp)
        fallen = backend.stats()
        assert fallen["falls"] == 1 and fallen["pelvis_height_min_m"] < FALL_HEIGHT_M
        assert 1.0 < fallen["fall_times_s"][0] < 3.0
    finally:
        backend.disconnect()
