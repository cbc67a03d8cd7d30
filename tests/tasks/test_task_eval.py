"""`omniclone task eval` serves a policy through vla-serve's own loop on seeded layouts and scores every trial with
the scene's success rule (here an untrained ACT: it fails, and says how)."""

import json

import pytest


@pytest.mark.slow
def test_an_untrained_policy_is_served_and_scored(tmp_path):
    from omniclone.cli import main
    from omniclone.vla.untrained import untrained_act_checkpoint

    policy = untrained_act_checkpoint(tmp_path / "act", chunk_size=16, image_shape=(96, 128))
    out = tmp_path / "eval.json"
    assert main(["task", "eval", "pick_place", "--policy", str(policy), "--trials", "2", "--max-seconds", "3",
                 "--inference", "thread", "--out", str(out)]) == 0
    summary = json.loads(out.read_text())
    assert summary["trials"] == 2 and summary["seeds"] == [1000, 1001]
    assert summary["successes"] == 0 and summary["success_rate"] == 0.0  # a cube nobody picked up is not in the zone
    assert summary["failure_reasons"].get("outside the zone") == 2
    for trial in summary["per_trial"]:
        assert 2.5 < trial["seconds"] < 30 and trial["chunks_executed"] >= 1  # the policy really ran, in real time
        assert "outside the zone" in trial["unmet"] and trial["time_to_success_s"] is None
