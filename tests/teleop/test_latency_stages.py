"""`teleop serve`'s per-frame latency stages time what their names say: a slowed controller lands in `policy`,
slowed target limits in `pd_target`, each alone (real sockets, the simulated G1)."""

import pytest

from tests.runtime.test_loop import SLOW_S, SlowController, SlowLimits
from tests.teleop.pipeline import run_pipeline

pytestmark = pytest.mark.realtime


@pytest.mark.parametrize("slow", ["policy", "pd_target"])
def test_a_slowed_step_lands_in_its_own_latency_stage(slow):
    p = run_pipeline(1.5, controller=SlowController() if slow == "policy" else None, limits=SlowLimits() if slow == "pd_target" else None, tail_s=0.2)
    lat = p.report["latency"]
    other = "pd_target" if slow == "policy" else "policy"
    assert lat["frames"] > 50
    assert lat[f"{slow}_p50_ms"] >= SLOW_S * 1e3
    assert lat[f"{other}_p50_ms"] < 0.5 * SLOW_S * 1e3, lat
