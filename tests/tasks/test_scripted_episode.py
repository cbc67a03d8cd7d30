"""The scripted operator on the default tracker in the pick_place scene, straight on G1Sim: the hand really grasps
(the cube rises with it), lets go, and the robot stays up; the verdict is the scene's success rule."""

import pytest

from omniclone.embodiment.task_layout import sample_layout
from omniclone.sim.task_success import task_outcome


@pytest.fixture(scope="module")
def episodes():
    from omniclone.controller.spec import make_controller
    from omniclone.embodiment.actuation import actuation_of
    from omniclone.sim.g1sim import G1Sim, G1SimConfig
    from omniclone.tasks.episode import run_scripted_episode

    _, controller = make_controller("default")
    with G1Sim(G1SimConfig(scene="pick_place", actuation=actuation_of(controller))) as sim:
        out = []
        for seed in (0, 3, 4):
            layout = sample_layout("pick_place", seed)
            figures = run_scripted_episode(layout, controller, sim)
            out.append((layout, figures, task_outcome(sim, layout)))
        return out


def test_the_hand_lifts_the_cube_and_lets_it_go_with_the_robot_upright(episodes):
    lifted = [f.cube_lift for _, f, _ in episodes]
    # Measured: 9-10 cm on these seeds (the plan lifts 10 cm); a cube pushed or dropped rises < 2 cm.
    assert sum(lift > 0.05 for lift in lifted) >= 2, lifted
    for layout, figures, outcome in episodes:
        assert not figures.fell and outcome.robot_upright
        assert outcome.released, f"seed {layout.seed}: the hand still touches the cube after the release"
        assert outcome == figures.outcome  # the verdict is the success rule on the end state


def test_the_verdict_matches_where_the_cube_came_to_rest(episodes):
    for layout, figures, outcome in episodes:
        assert outcome.success == (outcome.object_in_zone and outcome.object_resting and outcome.released and outcome.robot_upright)
        assert outcome.success or outcome.failure  # a failed episode says why
    assert any(o.success for _, _, o in episodes)


def test_the_squat_task_squats_below_the_fall_height_without_falling_and_carries_the_cube_up():
    """The shelf task's squat takes the pelvis below FALL_HEIGHT_M with only the soles on the floor: not a fall."""
    from omniclone.controller.spec import make_controller
    from omniclone.embodiment.actuation import actuation_of
    from omniclone.sim.g1sim import FALL_HEIGHT_M, G1Sim, G1SimConfig
    from omniclone.tasks.episode import run_scripted_episode

    _, controller = make_controller("default")
    with G1Sim(G1SimConfig(scene="squat_pick_place", actuation=actuation_of(controller))) as sim:
        runs = [run_scripted_episode(sample_layout("squat_pick_place", seed), controller, sim) for seed in (0, 2)]
    # measured: the pelvis down to 0.41 m (plan 0.45), the cube up 44 cm from the 0.40 m shelf, set down in the zone
    for figures in runs:
        assert figures.pelvis_min < FALL_HEIGHT_M - 0.02 and not figures.fell and figures.outcome.robot_upright
        assert figures.cube_lift > 0.3 and figures.wrist_error_at_grasp < 0.03
    assert any(f.outcome.success for f in runs), [f.outcome.failure for f in runs]
