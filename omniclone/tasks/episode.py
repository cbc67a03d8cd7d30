"""One scripted episode straight on `G1Sim` (no network, no recorder): the quick check of the operator and the tracker.

The stream a robot loop gets from the teleop FIFO is modelled as it is there: the operator sends one frame per
tick, the robot tracks what arrived a tick before, and the tracker's look-ahead repeats the newest frame.
`omniclone task record` runs the same operator through the real path (UDP, receiver, FIFO, omniclone_g1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omniclone.embodiment.bodies import HAND_INDICES
from omniclone.embodiment.task_layout import TaskLayout
from omniclone.sim.task_success import TaskOutcome, task_outcome
from omniclone.tasks.operator import ScriptedOperator, operator_for
from omniclone.tasks.plan import RIGHT

SETTLE_S: float = 0.5


@dataclass
class EpisodeFigures:
    outcome: TaskOutcome
    wrist_error_at_grasp: float  # m, planned vs measured right wrist when the hand starts to close
    cube_lift: float  # m, highest the cube rose above its start
    fell: bool
    ticks: int  # policy ticks the episode ran: the plan, every gate's wait, the re-grasps and the settle
    waited: dict[str, int]  # frames the operator held at each gate
    regrasps: int  # grasps the operator tried again
    regrasp_frames: int  # frames those tries added
    plan_frames: int  # the plan's own length, without the waits
    pelvis_min: float  # m, the lowest the robot's pelvis went (a squat's depth)


def run_scripted_episode(layout: TaskLayout, controller, sim, operator: ScriptedOperator | None = None,
                         reference_delay: int = 0) -> EpisodeFigures:
    """The operator's episode of `layout` tracked by `controller` on a task-scene `sim` (built for the controller's actuation);
    `reference_delay`: ticks between the operator sending a frame and the robot tracking it (0: the next tick)."""
    if operator is None:
        operator = operator_for(layout)
    plan = operator.plan
    fps = plan.targets.fps
    horizon = int(getattr(controller, "horizon", 0))
    sent = [operator.frame(0)]
    tracked_frame = lambda: sent[max(len(sent) - 1 - reference_delay, 0)]  # noqa: E731
    window = lambda: [tracked_frame()] * (horizon + 1)  # noqa: E731
    state = sim.reset(sent[0], layout=layout)
    controller.reset(state, window())
    start_z = sim.object_pose()[0][2]
    close_i = int(round(next(p.start for p in plan.phases if p.name == "close") * fps))
    settle = int(round(SETTLE_S * fps))
    lift, grasp_error, fell, end_k, pelvis_min = 0.0, float("nan"), False, None, float("inf")
    for k in range(operator.max_frames + settle):
        tracked = tracked_frame()
        action = controller.act(state, window())
        sim.step(action.joint_targets, action.head_targets, tracked.hand_pos)
        state = sim.state()
        wrist = state.body_pos[HAND_INDICES[RIGHT]]
        cube = sim.object_pose()[0]
        operator.observe(k, wrist, state.body_quat[HAND_INDICES[RIGHT]], cube)
        if operator.index == close_i and np.isnan(grasp_error):
            grasp_error = float(np.linalg.norm(plan.targets.hand_pos[close_i, RIGHT] - wrist))
        sent.append(operator.frame(k + 1))
        lift = max(lift, float(cube[2] - start_z))
        fell |= sim.fallen()
        pelvis_min = min(pelvis_min, float(state.root_pos[2]))
        if end_k is None and operator.done:
            end_k = k + settle
        if end_k is not None and k >= end_k:
            break
    return EpisodeFigures(task_outcome(sim, layout), grasp_error, lift, fell, k + 1, dict(operator.waited),
                          operator.regrasps, operator.regrasp_frames,
                          operator.num_frames, pelvis_min)
