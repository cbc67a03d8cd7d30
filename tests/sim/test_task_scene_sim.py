"""G1Sim in the task scenes: a power grasp lifts the cube by contact and friction, the success rule, the head camera."""

import mujoco
import numpy as np
import pytest

from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, DEFAULT_ROOT_HEIGHT, JOINT_NAMES
from omniclone.embodiment.hand_model import grasp_point, power_grasp_closures
from omniclone.embodiment.hands import HAND_JOINT_NAMES, NUM_HAND_JOINTS
from omniclone.embodiment.scene import build_g1_spec
from omniclone.embodiment.task_layout import sample_layout
from omniclone.sim.g1sim import G1Sim, G1SimConfig
from omniclone.sim.task_success import task_outcome

RIGHT_ARM = [JOINT_NAMES.index(n) for n in JOINT_NAMES if n.startswith(("right_shoulder", "right_elbow", "right_wrist"))]
ARM_GUESS = np.array([-0.06, -0.05, -0.09, 0.58, 0.05, -0.52, -0.18])  # a right-arm pose near the side grasp
CUBE_IN_PELVIS = np.array([0.30, -0.16])  # where the test stands the robot: the cube 30 cm ahead, 16 cm right
THUMB_ROTATION = HAND_JOINT_NAMES.index("right_hand_thumb_rotation")
RIGHT_FINGERS = slice(HAND_JOINT_NAMES.index("right_hand_pinky"), THUMB_ROTATION)


@pytest.fixture(scope="module")
def welded():
    """pick_place G1Sim whose torso is held by a test-only weld to the world (the fixture, not the grasp)."""
    config = G1SimConfig(scene="pick_place")
    spec = build_g1_spec(config.scene_options)
    weld = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name1="torso_link", objtype=mujoco.mjtObj.mjOBJ_BODY)
    weld.name = "test_torso_weld"
    weld.solref = [0.01, 1.0]
    with G1Sim(config, model=spec.compile()) as sim:
        yield sim


def _stand_at_cube(sim: G1Sim, layout) -> np.ndarray:
    """Reset, stand the robot so the cube sits at CUBE_IN_PELVIS (pelvis yawed like the cube), weld the torso there,
    and pose the right arm (IK) so the open hand's grasp point is at the cube. Returns joint targets, root pose."""
    m, d = sim.model, sim.data
    sim.reset(layout=layout)
    cube, _ = sim.object_pose()
    yaw = layout.object_yaw
    rz = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    root = np.array([*(cube[:2] - rz[:2, :2] @ CUBE_IN_PELVIS), DEFAULT_ROOT_HEIGHT])
    quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    sim.set_kinematic(root, quat, DEFAULT_JOINT_POS)
    torso = m.body("torso_link").id
    r_torso = d.xmat[torso].reshape(3, 3)
    q_inv = d.xquat[torso] * np.array([1.0, -1.0, -1.0, -1.0])
    m.eq_data[m.equality("test_torso_weld").id] = [0, 0, 0, *(-r_torso.T @ d.xpos[torso]), *q_inv, 1.0]
    joints = DEFAULT_JOINT_POS.copy()
    joints[RIGHT_ARM] = _arm_ik(sim, cube - rz @ grasp_point("right", layout.object_edge), rz, ARM_GUESS)
    sim.set_kinematic(root, quat, joints)
    mujoco.mj_forward(m, d)
    return joints, root, quat


def _arm_ik(sim: G1Sim, wrist_pos: np.ndarray, wrist_rot: np.ndarray, guess: np.ndarray) -> np.ndarray:
    """Right-arm joint angles placing the wrist-yaw link at (wrist_pos, wrist_rot): damped least squares."""
    m, d = sim.model, sim.data
    qa = np.array([m.joint(JOINT_NAMES[i]).qposadr[0] for i in RIGHT_ARM])
    va = np.array([m.joint(JOINT_NAMES[i]).dofadr[0] for i in RIGHT_ARM])
    lo, hi = (np.array([m.joint(JOINT_NAMES[i]).range[k] for i in RIGHT_ARM]) for k in (0, 1))
    w = m.body("right_wrist_yaw_link").id
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    d.qpos[qa] = guess
    for _ in range(300):
        mujoco.mj_kinematics(m, d)
        r = d.xmat[w].reshape(3, 3)
        err = np.concatenate([wrist_pos - d.xpos[w], 0.25 * sum(np.cross(r[:, i], wrist_rot[:, i]) for i in range(3))])
        mujoco.mj_jacBody(m, d, jp, jr, w)
        jac = np.vstack([jp[:, va], 0.5 * jr[:, va]])
        d.qpos[qa] = np.clip(d.qpos[qa] + 0.5 * jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(6), err), lo, hi)
    assert np.linalg.norm(err) < 1e-4, "test IK did not reach the grasp pose"
    return d.qpos[qa].copy()


def _grasp_and_lift(sim: G1Sim, layout, close: bool, release: bool = False) -> dict:
    """Open hand at the cube; if `close`, the power-grasp schedule (thumb rotates in, then fingers and bend close, 1 s);
    the arm lifts the wrist 12 cm (1.5-2.5 s) through PD targets with a slow integral term against gravity sag.
    With `release`: back down (3-4 s), open (4.2 s), hand away 6 cm against the palm normal and up 4 cm (4.5-5.5 s)."""
    joints, root, quat = _stand_at_cube(sim, layout)
    m, d = sim.model, sim.data
    cube0, _ = sim.object_pose()
    w = m.body("right_wrist_yaw_link").id
    q_grasp = joints[RIGHT_ARM].copy()
    rz = d.xmat[w].reshape(3, 3).copy()
    wrist0 = d.xpos[w].copy()
    q_lift = _arm_ik(sim, wrist0 + [0.0, 0.0, 0.12], rz, q_grasp)
    q_down = _arm_ik(sim, wrist0 + [0.0, 0.0, 0.005], rz, q_grasp)
    q_away = _arm_ik(sim, wrist0 + [0.0, 0.0, 0.04] - 0.06 * rz[:, 1], rz, q_grasp)  # rz[:, 1]: the palm normal
    sim.set_kinematic(root, quat, joints)
    mujoco.mj_forward(m, d)
    qa = np.array([m.joint(JOINT_NAMES[i]).qposadr[0] for i in RIGHT_ARM])
    pd, hands, integral = joints.copy(), np.zeros(NUM_HAND_JOINTS), np.zeros(len(RIGHT_ARM))
    rise, dist = [], []
    for k in range(int((6.0 if release else 5.0) / sim.control_dt)):
        t = k * sim.control_dt
        if close:
            hands = power_grasp_closures("right", t) if not (release and t >= 4.2) else np.zeros(NUM_HAND_JOINTS)
        q_ref = q_grasp + np.clip((t - 1.5) / 1.0, 0.0, 1.0) * (q_lift - q_grasp)
        if release and t >= 3.0:
            q_ref = q_lift + np.clip(t - 3.0, 0.0, 1.0) * (q_down - q_lift)
        if release and t >= 4.5:
            q_ref = q_down + np.clip(t - 4.5, 0.0, 1.0) * (q_away - q_down)
        integral += 0.05 * (q_ref - d.qpos[qa])
        pd[RIGHT_ARM] = q_ref + integral
        sim.step(pd, hand_targets=hands)
        pos, _ = sim.object_pose()
        sim.state()
        hand_point = d.xpos[w] + d.xmat[w].reshape(3, 3) @ grasp_point("right", layout.object_edge)
        rise.append(pos[2] - cube0[2])
        dist.append(np.linalg.norm(pos - hand_point))
    return dict(rise=np.array(rise), dist=np.array(dist), dt=sim.control_dt, cube_shift=float(np.linalg.norm(pos[:2] - cube0[:2])))


@pytest.mark.parametrize("seed", [0, 4])
def test_closed_fingers_lift_the_cube_and_open_fingers_leave_it(welded, seed):
    layout = sample_layout("pick_place", seed)
    held = _grasp_and_lift(welded, layout, close=True)
    hold = slice(int(2.5 / held["dt"]), None)  # from the end of the lift to 5 s: 2.5 s
    assert held["rise"][hold].min() >= 0.05, held["rise"][hold].min()
    assert held["dist"][hold].max() < 0.03, held["dist"][hold].max()
    closures = welded.hand_closures()
    assert closures[RIGHT_FINGERS].min() < 0.9  # the fingers stopped on the cube, not at full closure
    assert closures[:6].max() < 0.01  # the left hand was left open
    outcome = task_outcome(welded, layout)
    assert not outcome.released and not outcome.success and not outcome.object_resting

    left = _grasp_and_lift(welded, layout, close=False)
    # The open palm, pressed flat against the cube's side, drags it up ~1 cm before it slips off (elliptic cones).
    assert np.abs(left["rise"]).max() < 0.02 and abs(left["rise"][-1]) < 0.002
    assert left["dist"][-1] > 0.08  # the hand went up without it


def test_a_lifted_cube_put_back_and_released_rests_released_on_the_table(welded):
    layout = sample_layout("pick_place", 1)
    run = _grasp_and_lift(welded, layout, close=True, release=True)
    assert run["rise"][int(2.5 / run["dt"]) : int(3.0 / run["dt"])].min() >= 0.05  # it was lifted
    assert run["dist"][-1] > 0.05  # and left behind
    outcome = task_outcome(welded, layout)
    assert outcome.released and outcome.object_resting, outcome
    assert abs(outcome.object_height_error) < 3e-3
    assert run["cube_shift"] < 0.03  # put down about where it was picked
    assert not outcome.object_in_zone and not outcome.success  # the start is 12+ cm from the target


def test_success_rule_on_a_cube_placed_in_and_out_of_the_zone():
    with G1Sim(G1SimConfig(scene="pick_place")) as sim:
        layout = sample_layout("pick_place", 2)
        for where, expect in (("target", True), ("start", False)):
            sim.reset(layout=layout)
            if where == "target":
                a = sim._task_qpos_adr()
                sim.data.qpos[a : a + 3] = [layout.target_centre[0] + 0.02, layout.target_centre[1] - 0.01, layout.table.top_centre[2] + layout.object_edge / 2]
                mujoco.mj_forward(sim.model, sim.data)
            for _ in range(10):  # 0.2 s: the cube settles, the robot is still standing
                sim.step(DEFAULT_JOINT_POS)
            out = task_outcome(sim, layout)
            assert out.robot_upright and out.released and out.object_resting, out
            assert out.object_in_zone is expect and out.success is expect, out
            if expect:
                assert out.object_xy_error == pytest.approx(np.hypot(0.02, 0.01), abs=2e-3)
                assert abs(out.object_height_error) < 2e-3
            else:
                assert out.object_xy_error >= 0.12 - 1e-9  # the layout keeps the start 12 cm from the target


def test_free_hands_reach_their_closures_and_the_default_pose_still_stands():
    with G1Sim(G1SimConfig(scene="pick_place")) as sim:
        sim.reset()
        np.testing.assert_allclose(sim.hand_closures(), 0.0, atol=1e-12)
        target = np.linspace(0.0, 0.9, NUM_HAND_JOINTS)
        for _ in range(10):  # 0.2 s, as the empty scene's test of the default pose
            sim.step(DEFAULT_JOINT_POS, hand_targets=target)
        s = sim.state()
        assert 0.65 < s.root_pos[2] < 0.8
        assert np.abs(s.joint_pos - DEFAULT_JOINT_POS).max() < 0.25
        np.testing.assert_allclose(sim.hand_closures(), target, atol=0.05)


# The low shelf is below the default -30 deg view: the squat task's operator looks down first.
@pytest.mark.parametrize(("task", "head_pitch_deg"), [("pick_place", None), ("squat_pick_place", -60.0)])
def test_head_camera_sees_the_table_and_the_cube(task, head_pitch_deg):
    layout = sample_layout(task, 0)
    with G1Sim(G1SimConfig(scene=task)) as sim:
        head = None if head_pitch_deg is None else np.array([0.0, np.radians(head_pitch_deg)])
        sim.reset(layout=layout, head=head)
        image = sim.render()
    assert image.shape == (480, 640, 3)
    from PIL import Image

    Image.fromarray(image).save(f"/tmp/omniclone_head_camera_{task}.png")  # for a look; not an artefact

    r, g, b = (image[..., i].astype(float) for i in range(3))
    cube = (r > 120) & (g < 0.45 * r) & (b < 0.3 * r)  # the red cube (OBJECT_RGBA under the scene's lights)
    table = (r > 100) & (g > 0.6 * r) & (g < 0.85 * r) & (b > 0.35 * r) & (b < 0.65 * r)  # the wooden top
    assert cube.sum() > 300, cube.sum()  # a 5-6 cm cube ~0.5 m away covers hundreds of pixels
    assert table.sum() > 20000, table.sum()
    ys, xs = np.nonzero(cube)
    assert ys.mean() > 240  # below the image centre: the head looks down 30 deg at the support
    # the table's cube starts on the robot's right (y < 0): right of the image centre; the shelf's on its left (y > 0)
    assert abs(layout.object_pos[1]) > 0.01 and (xs.mean() > 320) == (layout.object_pos[1] < 0), (xs.mean(), layout.object_pos)


def test_the_default_tracker_stands_with_the_hands_on():
    from omniclone.controller.tracker import default_tracker
    from omniclone.runtime.reference import standing_frame

    controller = default_tracker()
    with G1Sim(G1SimConfig(scene="pick_place", actuation=controller.actuation)) as sim:
        state = sim.reset()
        controller.reset(state, [standing_frame(state, 0.0)] * (controller.horizon + 1))
        heights = []
        for k in range(250):  # 5 s; the hands close halfway after 1 s
            action = controller.act(state, [standing_frame(state, k * sim.control_dt)] * (controller.horizon + 1))
            sim.step(action.joint_targets, hand_targets=np.full(NUM_HAND_JOINTS, 0.5 if k >= 50 else 0.0))
            state = sim.state()
            heights.append(state.root_pos[2])
        assert min(heights) > 0.72 and np.linalg.norm(state.root_pos[:2]) < 0.05
        np.testing.assert_allclose(sim.hand_closures(), 0.5, atol=0.05)


def test_the_empty_scene_has_no_task_object_nor_hands():
    with G1Sim() as sim:
        assert sim.task is None and not sim.has_hands
        with pytest.raises(ValueError, match="needs a task scene"):
            sim.reset(layout=sample_layout("pick_place", 0))
        with pytest.raises(RuntimeError, match="no task object"):
            sim.object_pose()
        with pytest.raises(RuntimeError, match="no physical hands"):
            sim.hand_closures()
        sim.step(DEFAULT_JOINT_POS, hand_targets=np.ones(NUM_HAND_JOINTS))  # ignored, as head targets without a head
