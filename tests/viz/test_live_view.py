"""`LiveView` as a loop's per-tick hook: what reaches the .rrd, the tracking error it computes, a bounded queue."""

from __future__ import annotations

import numpy as np
import pytest

from omniclone.embodiment import DEFAULT_JOINT_POS
from omniclone.embodiment.bodies import NUM_BODIES
from omniclone.embodiment.frame_kinematics import FrameKinematics
from omniclone.embodiment.state import RobotState
from omniclone.motion.frame import ReferenceFrame
from omniclone.viz.live_view import LiveView, LiveViewConfig
from tests.viz.rrd import column, rows, series


Z3, Z29 = np.zeros(3), np.zeros(29)
UPRIGHT = np.array([1.0, 0.0, 0.0, 0.0])


def _state(t: float, joints: np.ndarray, root: np.ndarray, kin: FrameKinematics | None = None) -> RobotState:
    body = None if kin is None else kin.body_poses(root, UPRIGHT, joints)[0]
    return RobotState(t, joints, Z29, root, UPRIGHT, Z3, Z3, UPRIGHT, Z3, body_pos=body)


def _frame(t: float, joints: np.ndarray, root: np.ndarray) -> ReferenceFrame:
    return ReferenceFrame(t, root, UPRIGHT, joints, Z29, Z3, Z3)  # no body poses: the view computes them


def test_every_tick_reaches_the_recording_with_its_tracking_error_and_latency(tmp_path):
    """300 ticks: the reference on the robot (error 0), then shifted 0.1 m (body error 0.1 m), then joints +0.05 rad."""
    path = tmp_path / "view.rrd"
    kin = FrameKinematics()
    view = LiveView(LiveViewConfig(serve=False, save_path=path, pose_hz=20.0, max_queued_ticks=1000))
    view.open()
    root = np.array([0.3, -0.2, 0.78])
    for k in range(300):
        joints = DEFAULT_JOINT_POS + 0.2 * np.sin(k / 15.0)
        ref_root = root + (np.array([0.1, 0.0, 0.0]) if 100 <= k < 200 else 0.0)
        ref_joints = joints + (0.05 if k >= 200 else 0.0)
        latency = {"policy": 1.5, "network": 0.25 + k / 1000} if k % 2 == 0 else None  # every other tick carries a frame
        view.log_tick(k, _state(0.02 * k, joints, root, kin), _frame(0.02 * k, ref_joints, ref_root), latency, mode="tracking" if k < 250 else "safe_hold")
    view.close()
    stats = view.stats()
    assert stats["queued"] == stats["logged_ticks"] == 300 and stats["dropped"] == 0
    got = rows(path)
    assert got["/tracking_error"] == 300 and got["/latency"] == 150
    assert got["/mode"] == 2  # logged on change only
    # 3-D: one pose per batch, 30 links and 29 bones (the MJCF tree) each
    assert got["/world/robot/bodies"] == got["/world/reference/bodies"] == stats["logged_poses"] >= 1
    _, pts = column(path, "/world/robot/bodies", "Points3D:positions")
    assert all(len(p) == NUM_BODIES for p in pts)
    _, bones = column(path, "/world/reference/bones", "LineStrips3D:strips")
    assert all(len(b) == NUM_BODIES - 1 and all(len(seg) == 2 for seg in b) for b in bones)
    ticks, err = series(path, "/tracking_error")
    body_err, joint_err = err["body_position_m"], err["joint_rms_rad"]
    np.testing.assert_array_equal(ticks, np.arange(300))
    np.testing.assert_allclose(body_err[:100], 0.0, atol=1e-9)
    np.testing.assert_allclose(body_err[100:200], 0.1, atol=1e-9)
    np.testing.assert_allclose(joint_err[:200], 0.0, atol=1e-12)
    np.testing.assert_allclose(joint_err[200:], 0.05, atol=1e-12)
    assert body_err[200:].min() > 0.0  # bent joints move the links
    lat_ticks, latency = series(path, "/latency")
    assert list(latency) == ["policy", "network"]  # the loop's names, in its order
    np.testing.assert_array_equal(lat_ticks, np.arange(0, 300, 2))
    np.testing.assert_allclose(latency["network"], 0.25 + lat_ticks / 1000)
    np.testing.assert_allclose(latency["policy"], 1.5)


def test_a_full_queue_drops_ticks_and_counts_them(tmp_path):
    view = LiveView(LiveViewConfig(serve=False, save_path=tmp_path / "v.rrd", pose_hz=0.2, max_queued_ticks=10))
    view.open()
    state = _state(0.0, DEFAULT_JOINT_POS.copy(), np.array([0.0, 0.0, 0.78]))
    for k in range(50):  # faster than a 5 s drain period
        view.log_tick(k, state, None)
    view.close()
    assert (view.queued, view.dropped, view.logged_ticks) == (10, 40, 10)
    assert rows(tmp_path / "v.rrd")["/world/robot/bodies"] == 1 and "/tracking_error" not in rows(tmp_path / "v.rrd")


def test_the_view_must_be_served_or_saved():
    with pytest.raises(ValueError, match="neither served nor saved"):
        LiveViewConfig(serve=False)
    with pytest.raises(ValueError, match="pose rate must be positive"):
        LiveViewConfig(pose_hz=0.0)
