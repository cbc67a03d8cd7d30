"""What `lerobot-record --display_data=true` shows of omniclone_g1 in rerun: tracking error per joint group,
state and command of a group in one plot, the head camera (`omniclone.collect.display`)."""

from __future__ import annotations

import signal
import socket
import subprocess
import time

import numpy as np
import pytest

from omniclone import rotations as rot
from omniclone.collect.display import blueprint, group_entities, tracking_error
from omniclone.collect.layout import GROUPS, STATE_DIM, STATE_NAMES, default_command
from omniclone.viz.viewer import rerun_cli
from tests.collect.conftest import lerobot_record


def test_tracking_error_is_the_rms_per_group_and_the_waist_angle():
    command = default_command().to_vector()
    state = command.copy()
    assert np.all(tracking_error(state, command) == 0.0)
    a, b = GROUPS["left_arm"]
    state[a:b] += 0.1
    state[a] += 0.1  # one joint off by 0.2, six by 0.1
    w0, w1 = GROUPS["waist_orientation"]
    state[w0:w1] = rot.quat_mul(rot.axis_angle_to_quat(np.array([0.0, 0.3, 0.0])), command[w0:w1])
    err = dict(zip(GROUPS, tracking_error(state, command), strict=True))
    assert err["left_arm"] == pytest.approx(np.sqrt((0.2**2 + 6 * 0.1**2) / 7))
    assert err["waist_orientation"] == pytest.approx(0.3)
    assert all(v == 0.0 for k, v in err.items() if k not in ("left_arm", "waist_orientation"))


def test_each_group_plot_holds_that_groups_state_and_command_entities():
    for group, (a, b) in GROUPS.items():
        obs, act = group_entities(group)
        assert obs == [f"observation.{k}" for k in STATE_NAMES[a:b]] and act == [f"action.{k}" for k in STATE_NAMES[a:b]]
    assert sum(len(group_entities(g)[0]) for g in GROUPS) == STATE_DIM  # every state value is in one group plot
    assert blueprint(with_camera=True) is not None and blueprint(with_camera=False) is not None


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_listening(port: int, proc: subprocess.Popen, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read()
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise AssertionError(f"rerun did not listen on {port} within {timeout_s} s")


@pytest.mark.slow
def test_lerobot_record_display_data_logs_the_group_views_and_the_tracking_error(tmp_path):
    """lerobot-record --display_data=true streams to a rerun server on loopback that saves what it receives; read it back."""
    from tests.viz.rrd import column, rows, view_names_and_contents

    port, rrd = _free_port(), tmp_path / "display.rrd"
    server = subprocess.Popen([rerun_cli(), "--save", str(rrd), "--bind", "127.0.0.1", "--port", str(port)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        _wait_listening(port, server)
        result = lerobot_record(tmp_path / "ds", tmp_path / "home", episodes=1, seconds=2, camera="synthetic",
                                extra=("--display_data=true", "--display_ip=127.0.0.1", f"--display_port={port}"))
        assert result.returncode == 0, result.stderr[-3000:]
        time.sleep(1.0)
    finally:
        server.send_signal(signal.SIGINT)
        try:
            server.wait(20)
        except subprocess.TimeoutExpired:
            server.kill()
    got = rows(rrd)
    n = got["/observation.left_hip_pitch_joint.pos"]
    assert n >= 5  # 2 s at up to 50 Hz; LeRobot's loop, logging ~100 values a step one by one, ran at 9-18 Hz on 2 loaded cores
    # the robot's tracking error: one row per step LeRobot logged, 9 groups, small while standing
    assert got["/tracking_error"] == n
    _, err = column(rrd, "/tracking_error", "Scalars:scalars", index="log_tick")
    err = np.asarray(err)
    assert err.shape == (n, len(GROUPS)) and np.all(np.isfinite(err))
    assert err[:, list(GROUPS).index("left_leg")].max() < 0.5  # rad: standing on the shipped tracker
    assert got["/action.left_hip_pitch_joint.pos"] == n
    static = rows(rrd, static=True)
    assert static["/observation.head"] == n  # LeRobot logs the head image as static: the latest one stays
    assert static["/observation.left_hip_pitch_joint.pos"] == static["/action.left_hip_pitch_joint.pos"] == 1  # our series names
    # LeRobot's layout, then ours replacing it: a plot per group with its state and command, the camera, the error
    layouts = view_names_and_contents(rrd)
    ours = [v for v in layouts if "left_arm: state vs command" in v]
    assert len(layouts) >= 2 and len(ours) == 1, layouts
    obs, act = group_entities("left_arm")
    assert sorted(ours[0]["left_arm: state vs command"]) == sorted(obs + act)
    assert {"head camera", "tracking error per group"} <= set(ours[0])
