"""`--view` of `teleop serve` and `vla-serve`: the options, their errors, and the VLA loop's hook with real chunks."""

from __future__ import annotations

import os
import socket

import numpy as np
import pytest

from omniclone.cli import main
from tests.viz.rrd import rows, series


@pytest.mark.parametrize("command", [["teleop", "serve"], ["vla-serve"]])
def test_help_names_the_view_options(command, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*command, "--help"])
    assert exc.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    for option in ("--view ", "--view-port PORT", "--view-grpc-port PORT", "--view-rate HZ", "--view-save FILE.rrd"):
        assert option in out, option
    assert "serve rerun's web viewer on loopback and print its URL" in out


def test_a_view_port_in_use_is_one_line_and_exit_2(tmp_path, capsys):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        code = main(["teleop", "serve", "--listen", "127.0.0.1:0", "--no-log", "--quiet", "--controller", "replay", "--view",
                     "--view-port", str(port), "--duration", "1"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err == f"omniclone teleop: error: --view-port {port}: cannot listen on 127.0.0.1:{port} (Address already in use); choose another port"
    assert main(["teleop", "serve", "--no-log", "--view", "--view-port", "0"]) == 2
    assert "--view-port must be a port number 1..65535, got 0" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:  # argparse's own error: usage, then one line
        main(["vla-serve", "--policy", "x", "--view-save", str(tmp_path / "no" / "v.rrd")])
    assert exc.value.code == 2
    assert "does not exist" in capsys.readouterr().err


def test_the_web_viewer_listens_on_loopback_only_and_is_gone_after_close():
    from omniclone.viz.viewer import WebViewer

    ports = []
    for _ in range(2):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            ports.append(s.getsockname()[1])
    viewer = WebViewer(web_port=ports[0], grpc_port=ports[1])
    url = viewer.start()
    pid = viewer._proc.pid
    try:
        assert url == f"http://127.0.0.1:{ports[0]}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{ports[1]}%2Fproxy"
        listening = open("/proc/net/tcp").read().split("\n")[1:]
        local = {line.split()[1] for line in listening if line.split() and line.split()[3] == "0A"}  # state LISTEN
        for port in ports:
            assert f"0100007F:{port:04X}" in local and f"00000000:{port:04X}" not in local  # 127.0.0.1, not 0.0.0.0
    finally:
        viewer.close()
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
    for port in ports:  # both ports free again
        with socket.socket() as s:
            s.bind(("127.0.0.1", port))


@pytest.mark.slow
def test_vla_serve_logs_robot_reference_and_latency_every_tick(tmp_path):
    from omniclone.runtime.sim_backend import SimBackend
    from omniclone.controller.base import JointReplayController
    from omniclone.vla.executor import ExecutorConfig
    from omniclone.vla.serve import ServeConfig, VLAServer
    from omniclone.viz.live_view import LiveView, LiveViewConfig
    from tests.vla.helpers import RampPolicy

    path = tmp_path / "vla.rrd"
    backend = SimBackend(camera="none")
    backend.connect()
    view = LiveView(LiveViewConfig(application="omniclone_vla", serve=False, save_path=path))
    view.open()
    try:
        config = ServeConfig(executor=ExecutorConfig(chunk=16, exec_steps=8), log_path=None)
        server = VLAServer(config, RampPolicy(chunk_size=16, sleep_s=0.02), backend, JointReplayController(), status_stream=None, view=view)
        report = server.run(duration_s=2.0)
    finally:
        view.close()
        backend.disconnect()
    got = rows(path)
    assert view.dropped == 0 and got["/latency"] == got["/tracking_error"] == report["ticks"] >= 60
    assert got["/world/reference/bodies"] == got["/world/robot/bodies"] >= 5
    # the inference latency shown is the executor's own figure of each chunk (ms), at least the policy's 20 ms sleep
    _, latency = series(path, "/latency")
    assert list(latency) == ["tick_work", "wake_late", "inference"]
    assert np.isnan(latency["inference"][0]) and np.isfinite(latency["inference"][-1])  # NaN until the first chunk arrived
    assert np.all(latency["tick_work"] > 0) and np.all(np.isfinite(latency["wake_late"]))
    inference = latency["inference"][np.isfinite(latency["inference"])]
    shown = set(np.round(inference, 9))
    assert shown <= set(np.round(1e3 * np.asarray(server.executor.stats.latency_s), 9)) and min(shown) >= 20.0
    assert len(shown) >= 0.5 * report["chunks_received"]
