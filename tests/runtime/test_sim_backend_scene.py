"""The sim back-end in a task scene: physical fingers follow the hand targets, each episode's layout moves the cube
and target without a rebuild, the episode is scored by the scene's rule, and the render worker sees the moved furniture."""

import numpy as np
import pytest

from omniclone.embodiment.hands import NUM_HAND_JOINTS
from omniclone.embodiment.task_layout import sample_layout
from omniclone.runtime.backend import BackendConfig, make_backend
from omniclone.runtime.safety import Targets


@pytest.fixture(scope="module")
def backend():
    b = make_backend(BackendConfig(scene="pick_place", scene_seed=5, camera="none"))
    b.connect()
    yield b
    b.disconnect()


def test_the_first_layout_is_the_scene_seed_and_resets_draw_new_ones(backend):
    assert backend.layout == sample_layout("pick_place", 5)
    np.testing.assert_allclose(backend.sim.object_pose()[0], backend.layout.object_pos, atol=1e-9)
    nxt = sample_layout("pick_place", 6)
    backend.reset_pose(None, layout=nxt)
    assert backend.layout == nxt
    np.testing.assert_allclose(backend.sim.object_pose()[0], nxt.object_pos, atol=1e-9)
    with pytest.raises(ValueError, match="squat_pick_place layout does not fit the pick_place scene"):
        backend.reset_pose(None, layout=sample_layout("squat_pick_place", 0))


def test_hand_targets_drive_the_fingers_and_the_episode_is_scored(backend):
    backend.reset_pose(None, layout=sample_layout("pick_place", 7))
    state = backend.read_state()
    target = np.zeros(NUM_HAND_JOINTS)
    target[6:] = 0.6  # the right hand closes part way in free air
    for _ in range(25):
        backend.write_targets(Targets(state.joint_pos.copy(), np.zeros(2), target))
    hands = backend.read_hands()
    np.testing.assert_allclose(hands[6:], 0.6, atol=0.06)
    assert np.abs(hands[:6]).max() < 0.02
    outcome = backend.task_outcome()
    assert outcome is not None and not outcome.object_in_zone and outcome.object_resting and not outcome.success


def test_the_empty_scene_keeps_first_order_hands_and_has_no_task():
    b = make_backend(BackendConfig(camera="none"))
    b.connect()
    try:
        assert b.task_outcome() is None and not b.sim.has_hands and len(b._movable) == 0
        state = b.read_state()
        b.write_targets(Targets(state.joint_pos.copy(), np.zeros(2), np.full(NUM_HAND_JOINTS, 1.0)))
        assert 0.1 < b.read_hands()[0] < 0.3  # one 20 ms step of the 0.1 s first-order response
    finally:
        b.disconnect()


def test_the_episode_can_be_judged_from_another_thread_while_the_loop_steps(backend):
    """`task eval` judges each trial from its own thread while vla-serve's loop steps the sim; MuJoCo rebuilds its contact
    list inside every step, so an unguarded read once failed there (IndexError out of data.contact)."""
    import threading

    backend.reset_pose(None, layout=sample_layout("pick_place", 8))
    state = backend.read_state()
    targets = Targets(state.joint_pos.copy(), np.zeros(2), np.zeros(NUM_HAND_JOINTS))
    stop, seen, errors = threading.Event(), [], []

    def judge() -> None:
        try:
            while not stop.is_set():
                seen.append((backend.task_outcome(), backend.object_position()))
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    thread = threading.Thread(target=judge)
    thread.start()
    try:
        for _ in range(150):
            backend.write_targets(targets)
    finally:
        stop.set()
        thread.join()
    assert errors == [] and len(seen) > 10
    assert all(o is not None and p.shape == (3,) for o, p in seen)
