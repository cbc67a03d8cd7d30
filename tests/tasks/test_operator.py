"""The scripted operator's wrist lands where its plan puts it, on the default tracker in G1Sim (empty scene,
so only the reference is under test): the visual feedback closes most of the tracker's static wrist error."""

import numpy as np
import pytest

from omniclone import rotations as rot
from omniclone.embodiment.bodies import HAND_INDICES
from omniclone.embodiment.task_layout import sample_layout
from omniclone.tasks import operator as operator_module
from omniclone.tasks.operator import GATES, ScriptedOperator
from omniclone.tasks.grasp import home_wrists, right_hand_grasp
from omniclone.tasks.plan import GRASP_STANDOFF, PLACE_CLEARANCE, RETRACT_DISTANCE, RETRACT_RISE, RIGHT, plan_task

LAYOUT = sample_layout("pick_place", 0)
GRASP = right_hand_grasp(LAYOUT.object_edge)
LEAD = 2  # frames the stream runs ahead of the robot, as a FIFO with a 40 ms delay would


def _wrist_errors(plan, gain):
    from omniclone.bench.policies import bench_sim
    from omniclone.controller.spec import make_controller
    from omniclone.embodiment.actuation import actuation_of

    _, ctrl = make_controller("default")
    h = int(ctrl.horizon)
    op = ScriptedOperator(plan, gain=gain)
    queue = [op.frame(k) for k in range(LEAD + 1)]
    window = lambda: (queue + [queue[-1]] * (h + 1))[: h + 1]  # noqa: E731
    sim = bench_sim(actuation=actuation_of(ctrl))
    state = sim.reset(queue[0])
    ctrl.reset(state, window())
    errors, fell = [], False
    for k in range(op.num_frames - 1):
        action = ctrl.act(state, window())
        sim.step(action.joint_targets, action.head_targets)
        state = sim.state()
        wrist = state.body_pos[HAND_INDICES[RIGHT]]
        op.observe(k + 1, wrist)
        queue = queue[1:] + [op.frame(k + 1 + LEAD)]
        errors.append(np.linalg.norm(plan.targets.hand_pos[k + 1, RIGHT] - wrist))
        fell |= state.root_pos[2] < 0.5
    return np.array(errors), fell


@pytest.fixture(scope="module")
def pick_plan():
    return plan_task(LAYOUT, GRASP, *home_wrists())


def test_the_plan_visits_the_cube_and_the_target(pick_plan):
    plan, lay = pick_plan, pick_plan.layout
    fps = plan.targets.fps
    phases = {p.name: p for p in plan.phases}
    at = lambda name: plan.targets.hand_pos[int(round(phases[name].end * fps)), RIGHT] + plan.object_offset  # noqa: E731
    q = rot.quat_mul(rot.yaw_to_quat(np.array(lay.object_yaw)), np.array(GRASP.wrist_quat))
    np.testing.assert_allclose(plan.object_offset, rot.quat_apply(q, np.array(GRASP.object_in_wrist)), atol=1e-12)
    standoff = rot.quat_apply(q, np.array(GRASP.palm_normal)) * GRASP_STANDOFF
    np.testing.assert_allclose(at("close") + standoff, lay.object_pos, atol=1e-9)  # the grasp holds the cube's centre
    placed = at("place")  # in the hand: no stand-off
    assert np.hypot(*(placed[:2] - np.array(lay.target_centre[:2]))) < 1e-9
    assert placed[2] - (lay.target_centre[2] + lay.object_edge / 2) == pytest.approx(PLACE_CLEARANCE)  # let go just above the table
    assert 0 < PLACE_CLEARANCE < 0.01  # a short drop: not pressed into the table (the jammed finger), not thrown
    # After the release the open hand backs off against the palm's normal, farther than it came in, and rises.
    normal = rot.quat_apply(q, np.array(GRASP.palm_normal))
    backed = at("retract") - at("release")
    assert np.dot(backed, normal) == pytest.approx(-RETRACT_DISTANCE) and backed[2] == pytest.approx(RETRACT_RISE)
    approach = at("approach") - at("pre_grasp")
    assert RETRACT_DISTANCE > np.dot(approach, normal) > 0.0 and RETRACT_RISE > -approach[2] > 0.0
    closure = plan.closure
    assert closure[int(phases["close"].end * fps), 6:].min() > 0.99  # right hand closed once the close ends
    assert closure[int(phases["release"].end * fps), 6:].max() < 0.01  # the hand open again after the release
    assert closure[int(phases["approach"].end * fps), 6:].max() == 0.0  # and open while it comes around the cube
    assert closure[:, :6].max() == 0.0  # the left hand stays open


def test_feedback_puts_the_robot_wrist_on_the_plan(pick_plan, monkeypatch):
    monkeypatch.setattr(operator_module, "GATES", {})  # the plan's clock then runs with the robot's: errors line up by frame
    fps = pick_plan.targets.fps
    phases = {p.name: p for p in pick_plan.phases}
    grasp = slice(int(phases["approach"].end * fps), int(phases["close"].end * fps) - 1)
    with_feedback, fell = _wrist_errors(pick_plan, gain=2.0)
    without, _ = _wrist_errors(pick_plan, gain=0.0)
    assert not fell
    # Measured: ~10 mm with feedback, ~45 mm without, while the hand closes on the cube.
    assert with_feedback[grasp].mean() < 0.02
    assert without[grasp].mean() > 2 * with_feedback[grasp].mean()


def _run_clock(plan, wrist_of, cube_of):
    """The operator's plan index per tick when the robot's wrist and the held cube are `wrist_of(i)` / `cube_of(i)` for plan frame i."""
    op = ScriptedOperator(plan)
    indices = [op.index]
    op.frame(0)
    for k in range(op.max_frames + 5):
        i = op.index
        op.observe(k, wrist_of(i), None, cube_of(i))
        op.frame(k + 1)
        indices.append(op.index)
    return op, np.array(indices)


def test_the_operator_waits_at_its_gates_until_the_robot_is_there_and_no_longer_than_their_limit(pick_plan):
    plan, fps = pick_plan, pick_plan.targets.fps
    planned_wrist = lambda i: plan.targets.hand_pos[i, RIGHT]  # noqa: E731
    planned_cube = lambda i: planned_wrist(i) + plan.object_offset  # noqa: E731
    # On the plan at every frame: the clock never stops and the plan ends on time.
    op, on_plan = _run_clock(plan, planned_wrist, planned_cube)
    assert op.waited == {name: 0 for name in GATES} and op.done
    np.testing.assert_array_equal(on_plan[: op.num_frames], np.arange(op.num_frames))
    # The wrist 3 cm short of the grasp pose: the clock holds at the end of settle_grasp for the gate's limit, then goes on.
    op, short = _run_clock(plan, lambda i: planned_wrist(i) - [0.03, 0, 0], planned_cube)
    gate_end = int(round(next(p.end for p in plan.phases if p.name == "settle_grasp") * fps)) - 1
    limit = int(round(GATES["settle_grasp"][2] * fps))
    assert op.waited["settle_grasp"] == limit and op.waited["hover"] == 0 and op.done
    assert (short == gate_end).sum() == limit + 1
    # The held cube 2 cm off its planned place (horizontally) waits at the end of hover; 5 mm off (under 1 cm) does not.
    op, _ = _run_clock(plan, planned_wrist, lambda i: planned_cube(i) + [0.0, 0.02, 0.0])
    assert op.waited["hover"] == int(round(GATES["hover"][2] * fps)) and op.waited["settle_grasp"] == 0
    op, _ = _run_clock(plan, planned_wrist, lambda i: planned_cube(i) + [0.0, 0.005, 0.01])
    assert op.waited["hover"] == 0


def test_a_grasp_that_did_not_take_is_tried_again_from_where_the_cube_now_is(pick_plan):
    plan, fps = pick_plan, pick_plan.targets.fps
    phases = {p.name: p for p in plan.phases}
    approach_start = int(round(phases["approach"].start * fps))
    lift_end = int(round(phases["lift"].end * fps)) - 1
    moved = np.asarray(plan.layout.object_pos) + [0.02, -0.01, 0.0]  # the first try pushed the cube 2.2 cm and left it there
    op = ScriptedOperator(plan)
    op.frame(0)
    indices, grasped = [], False
    for k in range(op.max_frames + 5):
        i = op.index
        wrist = plan.targets.hand_pos[i, RIGHT] + op._shift_weight(i) * op.grasp_shift
        grasped |= op.regrasps == 1 and not op.rewinding and i >= int(round(phases["close"].end * fps))
        cube = wrist + plan.object_offset if grasped else moved  # the second try holds it
        op.observe(k, wrist, None, cube)
        op.frame(k + 1)
        indices.append(op.index)
    indices = np.array(indices)
    assert op.done and op.regrasps == 1
    first_end = int(np.argmax(indices == lift_end))
    back = int(np.argmax(indices[first_end:] == approach_start)) + first_end
    # The clock ran forward to the lift's end, straight back to the approach's start, then forward to the plan's end.
    assert np.all(np.diff(indices[:first_end + 1]) >= 0) and np.all(np.diff(indices[first_end:back + 1]) == -1)
    assert np.all(np.diff(indices[back:]) >= 0) and indices[-1] == op.num_frames - 1
    assert back - first_end == lift_end - approach_start
    # The second approach aims at where the cube is now (horizontally), and the shift is gone once the cube is carried.
    np.testing.assert_allclose(op.grasp_shift, [0.02, -0.01, 0.0], atol=1e-4)
    assert op._shift_weight(lift_end) == 1.0 and op._shift_weight(int(round(phases["carry"].end * fps))) == 0.0
    # A cube that fell off the table (or that the hand holds) is not tried again.
    for cube_at in (lambda i: np.asarray(plan.layout.object_pos) - [0, 0, 0.5], lambda i: plan.targets.hand_pos[i, RIGHT] + plan.object_offset):
        op = ScriptedOperator(plan)
        op.frame(0)
        for k in range(op.max_frames):
            i = op.index
            op.observe(k, plan.targets.hand_pos[i, RIGHT], None, cube_at(i))
            op.frame(k + 1)
        assert op.regrasps == 0 and op.done
