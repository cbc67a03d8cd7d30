"""The phase lock alone: bounded steps towards the target wait, the short way round, nothing when disabled."""

import pytest

from omniclone.teleop.phase import PhaseLock, PhaseLockConfig

PERIOD = 20_000_000


def test_steps_are_bounded_and_point_towards_the_target():
    lock = PhaseLock(PERIOD)
    assert lock.shift_for(6_000_000) == -250_000  # waited 4 ms too long: deadlines earlier, by the cap
    assert lock.shift_for(1_000_000) == 200_000  # 1 ms short of the 2 ms margin: later, by gain x error
    assert lock.shift_for(2_000_000) == 0
    assert lock.shift_for(2_500_000) == -100_000
    # waited 13 ms: 9 ms later puts the tick 2 ms after the due instant, shorter than 11 ms earlier
    assert lock.shift_for(13_000_000) == 250_000


def test_repeated_updates_converge_on_the_target_wait():
    for start, total in ((13_000_000, 9_000_000), (7_000_000, -5_000_000)):
        lock = PhaseLock(PERIOD)
        wait = start
        for _ in range(100):
            # a frame is released at the first tick after it falls due: shifting the ticks moves its wait modulo a period
            wait = (wait + lock.shift_for(wait)) % PERIOD
        assert wait == pytest.approx(2_000_000, abs=20_000)
        assert lock.total_shift_ns == pytest.approx(total, abs=20_000)


def test_disabled_lock_never_moves_the_loop():
    lock = PhaseLock(PERIOD, PhaseLockConfig(enabled=False))
    assert lock.shift_for(13_000_000) == 0 and lock.total_shift_ns == 0
    with pytest.raises(ValueError, match="period"):
        PhaseLock(0)


def test_a_new_session_is_acquired_in_one_move_then_tracked_in_bounded_steps():
    lock = PhaseLock(PERIOD)
    assert lock.shift_for(13_000_000, session=7) == 9_000_000  # acquired: the next tick lands 2 ms after due
    assert lock.shift_for(2_000_000, session=7) == 0
    assert lock.shift_for(6_000_000, session=7) == -250_000  # same session: bounded
    assert lock.shift_for(6_000_000, session=8) == -4_000_000  # the sender restarted: acquired again
    assert lock.acquisitions == 2
