"""The closed loop on the simulated G1: real threads, real physics, a policy with known chunks."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from omniclone.runtime.sim_backend import SimBackend
from omniclone.controller.base import JointReplayController
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS
from omniclone.vla.executor import ExecutorConfig
from omniclone.vla.serve import ServeConfig, VLAServer
from tests.vla.helpers import RAMP_JOINT, RampPolicy, ramp_value


class WindowRecorder(JointReplayController):
    """Joint replay that keeps the reference windows it was given (a tracker looking 5 ticks ahead)."""

    horizon = 5

    def __init__(self) -> None:
        self.windows = []

    def act(self, state, reference):
        self.windows.append(reference)
        return super().act(state, reference)


@pytest.mark.slow
def test_closed_loop_runs_the_configured_steps_per_chunk_in_the_simulated_g1(tmp_path):
    backend = SimBackend(camera="none")
    backend.connect()
    controller = WindowRecorder()
    status = io.StringIO()
    log = tmp_path / "serve.jsonl"
    config = ServeConfig(executor=ExecutorConfig(chunk=16, exec_steps=8, latency_margin_steps=3), task="wave", log_path=log)
    policy = RampPolicy(chunk_size=16, sleep_s=0.02)
    try:
        start_q = backend.read_state().joint_pos[RAMP_JOINT]
        report = VLAServer(config, policy, backend, controller, status_stream=status).run(duration_s=3.0)
        end_q = backend.read_state().joint_pos[RAMP_JOINT]
    finally:
        backend.disconnect()
    records = [json.loads(line) for line in log.read_text().splitlines()]
    started = [r for r in records if r["type"] == "chunk_started"]
    done = {r["seq"]: r for r in records if r["type"] == "chunk_done"}
    assert report["ticks"] >= 140 and report["chunks_executed"] >= 12
    assert report["chunks_stale"] == report["chunks_invalid"] == report["inference_errors"] == report["controller_errors"] == 0
    # a chunk whose successor had arrived by its boundary ran exactly --exec steps; on a loaded machine a
    # late successor makes it run on (never fewer steps, never a wait)
    on_time = 0
    for prev, nxt in zip(started, started[1:]):
        if prev["seq"] in done and nxt["arrival_tick"] <= prev["start_tick"] + 8:
            assert done[prev["seq"]]["executed"] == 8
            on_time += 1
        elif prev["seq"] in done:
            assert done[prev["seq"]]["executed"] > 8
    assert on_time >= 0.7 * (len(started) - 1)
    assert all(r["first_step"] == r["start_tick"] - r["obs_tick"] for r in started)
    # the tracker saw FK'd references 5 ticks ahead, 20 ms apart
    window = controller.windows[-1]
    assert len(window) == 6 and all(f.body_pos is not None and f.body_pos.shape == (30, 3) for f in window)
    assert np.diff([f.time for f in window]) == pytest.approx(np.full(5, 0.02))
    # the reference is the ramp at the current tick (chunks entered at their own step, whatever their age) ...
    last_tick = report["ticks"] - 1 + report["skipped_deadlines"]
    assert window[0].joint_pos[RAMP_JOINT] == pytest.approx(ramp_value(last_tick), abs=1e-9)
    # ... and it moved the simulated shoulder (joint replay has no balance: the G1 tips over after ~1 s,
    # the arm then meets the floor, so only part of the 0.75 rad is reached)
    assert end_q - start_q > 0.2 and start_q == pytest.approx(DEFAULT_JOINT_POS[RAMP_JOINT], abs=0.05)
    lines = [line for line in status.getvalue().splitlines() if line.strip()]  # tqdm redraws with \r
    assert len(lines) >= 3 and all(key in lines[-1] for key in ("chunk #", "age", "infer", "exec", "steps", "miss"))
    assert {"start", "tick", "summary", "end"} <= {r["type"] for r in records}
    assert (tmp_path / "serve.summary.json").is_file()


@pytest.mark.slow
def test_vla_serve_command_drives_the_sim_from_a_gr00t_server(tmp_path, capsys):
    """`omniclone vla-serve --policy zmq://...`: the remote back-end, the head camera and the CLI together."""
    from omniclone.cli import main
    from omniclone.vla.groot_server import ChunkPolicyService, GR00TPolicyServer

    from tests.viz.rrd import rows

    log, view = tmp_path / "remote.jsonl", tmp_path / "view.rrd"
    with GR00TPolicyServer(ChunkPolicyService(RampPolicy(sleep_s=0.01, needs_image=True))).start() as server:
        code = main(["vla-serve", "--policy", server.url, "--camera", "synthetic", "--duration", "2", "--task", "wave",
                     "--controller", "joint_replay", "--log", str(log), "--quiet", "--view-save", str(view)])
    assert code == 0
    out = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(out[-1])
    # --view-save: every tick's latency stages and both bodies in the recording, as the closing line says
    logged = rows(view)
    assert f"live view: {logged['/latency']} ticks and {logged['/world/robot/bodies']} 3-D poses logged, 0 ticks dropped" in out
    assert logged["/latency"] == summary["ticks"] and logged["/world/reference/bodies"] >= 5
    assert summary["chunks_executed"] >= 5 and summary["inference_errors"] == 0 and summary["chunks_invalid"] == 0
    start = json.loads(log.read_text().splitlines()[0])
    assert start["policy"] == f"GR00T policy server {server.url}" and start["task"] == "wave"


def test_vla_serve_refuses_what_it_cannot_serve(tmp_path, capsys):
    from omniclone.cli import main

    assert main(["vla-serve", "--policy", str(tmp_path), "--duration", "1"]) == 2
    assert "not a LeRobot policy checkpoint" in capsys.readouterr().err
    assert main(["vla-serve", "--policy", "x", "--chunk", "8", "--exec", "9"]) == 2
    assert "exec steps must be between 1 and the chunk length 8" in capsys.readouterr().err
    assert main(["vla-serve", "--policy", "zmq://127.0.0.1:1", "--timeout", "0.2", "--robot", "sim"]) == 2
    assert "no GR00T policy server answers" in capsys.readouterr().err


def test_a_policy_server_started_for_vla_serve_stops_when_its_parent_is_gone(monkeypatch):
    import os
    import time
    from types import SimpleNamespace

    from omniclone.commands.vla import _stop_with_parent
    from omniclone.vla.environment import PARENT_ENV

    server = SimpleNamespace(running=True)
    monkeypatch.setenv(PARENT_ENV, str(os.getppid()))
    _stop_with_parent(server)
    time.sleep(0.7)
    assert server.running  # its parent lives: it serves on
    orphan = SimpleNamespace(running=True)
    monkeypatch.setenv(PARENT_ENV, str(os.getppid() + 1_000_000))  # a parent that is not ours (re-parented: gone)
    _stop_with_parent(orphan)
    deadline = time.monotonic() + 5
    while orphan.running and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not orphan.running
