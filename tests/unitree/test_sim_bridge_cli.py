"""`omniclone sim-bridge` as a user runs it: clear error for a wrong interface, counters at exit."""

import json

import pytest

from omniclone.cli import main

pytestmark = pytest.mark.realtime  # wall-clock timing of a loop: runs alone, after the parallel part


def test_unknown_interface_is_a_clear_error(capsys):
    assert main(["sim-bridge", "--interface", "nosuch0", "--duration", "0.1"]) == 2
    assert "network interface 'nosuch0' not found; available: lo" in capsys.readouterr().err


def test_runs_for_a_duration_and_writes_stats(tmp_path, domain_id, capsys):
    path = tmp_path / "bridge.json"
    assert main(["sim-bridge", "--domain-id", str(domain_id), "--duration", "0.5", "--gantry", "--stats", str(path)]) == 0
    stats = json.loads(path.read_text())
    assert stats["mode"] == "hold" and stats["commands_received"] == 0
    assert 60 <= stats["steps"] <= 110 and stats["states_published"] == stats["steps"] + 1  # 200 Hz for 0.5 s
    assert "publishing rt/lowstate" in capsys.readouterr().out
