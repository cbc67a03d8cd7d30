"""The one engage / hold state machine: transitions and ramps with their spans."""

import pytest

from omniclone.runtime.engage import SAFE_HOLD, TRACKING, WAITING, Engagement


def test_waiting_tracking_safe_hold_and_back_each_with_its_ramp():
    e = Engagement(engage=1.0, hold=2.0)
    assert e.mode == WAITING and e.progress(0.0) is None
    assert e.update(0.0, live=False, stale=True) is None and e.mode == WAITING  # nothing to engage on yet
    assert e.update(1.0, live=True, stale=False) == TRACKING
    assert e.progress(1.25) == pytest.approx(0.25) and e.progress(1.5) == pytest.approx(0.5)
    assert e.progress(2.0) is None and e.progress(1.5) is None  # complete, and stays complete
    assert e.update(3.0, live=True, stale=False) is None
    assert e.update(4.0, live=False, stale=True) == SAFE_HOLD
    assert e.progress(5.0) == pytest.approx(0.5)  # the hold's span: 2
    assert e.update(5.0, live=False, stale=True) is None and e.mode == SAFE_HOLD
    assert e.update(7.0, live=True, stale=False) == TRACKING and e.progress(7.5) == pytest.approx(0.5)


def test_a_restarted_ramp_keeps_the_mode_and_a_zero_span_completes_at_once():
    e = Engagement(engage=0.0)
    assert e.update(0.0, live=True, stale=False) == TRACKING and e.progress(0.0) is None
    e = Engagement(engage=2.0)
    e.update(0.0, live=True, stale=False)
    e.restart_ramp(10.0)
    assert e.mode == TRACKING and e.progress(11.0) == pytest.approx(0.5)
