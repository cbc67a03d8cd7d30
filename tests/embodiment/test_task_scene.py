"""The task scenes and the physical hands: what is built, what collides with what, layouts applied without recompiling."""

import dataclasses

import mujoco
import numpy as np
import pytest

from omniclone.embodiment import hand_model as HM
from omniclone.embodiment.hands import HAND_CLOSED_ANGLE, HAND_JOINT_NAMES, angle_to_closure, closure_to_angle
from omniclone.embodiment.scene import SceneOptions, build_g1_model
from omniclone.embodiment.task_layout import TASK_NAMES, sample_layout
from omniclone.embodiment.task_scene import OBJECT_BODY, OBJECT_GEOM, SHELF_PREFIX, TABLE_PREFIX, TARGET_GEOM, apply_layout, refresh_body_bvh, task_of_model


@pytest.fixture(scope="module")
def models():
    return {task: build_g1_model(SceneOptions(scene=task)) for task in TASK_NAMES}


def test_empty_scene_is_unchanged_by_default():
    m = build_g1_model(SceneOptions())
    assert not SceneOptions().with_hands and SceneOptions(scene="pick_place").with_hands
    assert m.nu == 31 and m.neq == 0 and task_of_model(m) is None
    assert m.geom("right_hand_collision").contype == 1  # the rubber hand is still there
    with pytest.raises(ValueError, match="scene must be one of"):
        SceneOptions(scene="kitchen")


def test_task_scenes_build_with_hands_furniture_cube_and_marker(models):
    for task, m in models.items():
        assert task_of_model(m) == task
        assert m.nu == 31 + 12
        assert [m.actuator(m.nu - 12 + i).name for i in range(12)] == list(HAND_JOINT_NAMES)
        assert [m.joint(m.actuator_trnid[m.nu - 12 + i, 0]).name for i in range(12)] == list(HM.HAND_ACTUATED_JOINTS)
        assert m.neq == 10  # 4 fingers + thumb distal per hand
        for side in HM.HAND_SIDES:
            assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{side}_hand_collision") < 0
            assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_MESH, f"{side}_rubber_hand") < 0
        assert (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, SHELF_PREFIX) >= 0) == (task == "squat_pick_place")
        assert m.body(OBJECT_BODY).jntnum[0] == 1 and m.jnt_type[m.body(OBJECT_BODY).jntadr[0]] == mujoco.mjtJoint.mjJNT_FREE
        key = m.key("default")
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, key.id)
        np.testing.assert_allclose(d.qpos[m.joint("right_hand_index_proximal_joint").qposadr[0]], 0.0)
        np.testing.assert_allclose(d.qpos[m.joint("left_knee_joint").qposadr[0]], key.qpos[m.joint("left_knee_joint").qposadr[0]])


def test_hands_collide_with_task_objects_but_not_the_robot_nor_each_other(models):
    m = models["pick_place"]

    def collide(a: int, b: int) -> bool:
        return bool((m.geom_contype[a] & m.geom_conaffinity[b]) or (m.geom_contype[b] & m.geom_conaffinity[a]))

    hand = [g for g in range(m.ngeom) if HM.is_hand_geom(m.geom(g).name)]
    assert len(hand) == 2 * (1 + 4 * 2 + 3)
    robot = [g for g in range(m.ngeom) if m.geom(g).name.endswith("_collision")]
    assert robot and all(m.geom_contype[g] == 1 and m.geom_conaffinity[g] == 1 for g in robot)
    cube, table, floor, target = (m.geom(n).id for n in (OBJECT_GEOM, TABLE_PREFIX, "floor", TARGET_GEOM))
    for h in hand:
        assert collide(h, cube) and collide(h, table) and collide(h, floor)
        assert not any(collide(h, r) for r in robot)
        assert not any(collide(h, o) for o in hand)
        assert m.geom_friction[h, 0] == HM.HAND_FRICTION
    assert collide(cube, table) and collide(cube, floor) and collide(cube, robot[0])
    assert not collide(target, cube) and not any(collide(target, h) for h in hand)


def test_finger_masses_and_wrist_inertia(models):
    m = models["pick_place"]
    plain = build_g1_model(SceneOptions(scene="empty", hands=False))
    for side in HM.HAND_SIDES:
        w, w0 = m.body(f"{side}_wrist_yaw_link").id, plain.body(f"{side}_wrist_yaw_link").id
        assert m.body_mass[w] == pytest.approx(plain.body_mass[w0])  # the palm adds nothing: the link includes a hand
        np.testing.assert_allclose(m.body_inertia[w], plain.body_inertia[w0])
        assert m.body_subtreemass[w] - m.body_mass[w] == pytest.approx(HM.HAND_ADDED_MASS)
    assert HM.HAND_ADDED_MASS == pytest.approx(0.092)


def test_coupling_ratio_and_closure_map():
    np.testing.assert_allclose(angle_to_closure(closure_to_angle(np.linspace(0, 1, 12))), np.linspace(0, 1, 12))
    np.testing.assert_allclose(closure_to_angle(np.full(12, 2.0)), HAND_CLOSED_ANGLE)  # clipped
    m = build_g1_model(SceneOptions(scene="pick_place"))
    d = mujoco.MjData(m)
    prox, inter = m.joint("right_hand_index_proximal_joint"), m.joint("right_hand_index_intermediate_joint")
    d.ctrl[m.actuator("right_hand_index").id] = closure_to_angle(np.full(12, 0.5))[HAND_JOINT_NAMES.index("right_hand_index")]
    mujoco.mj_step(m, d, nstep=200)  # 1 s, finger free in the air
    q1, q2 = d.qpos[prox.qposadr[0]], d.qpos[inter.qposadr[0]]
    assert q1 == pytest.approx(0.5 * 1.62, abs=0.03)
    assert q2 / q1 == pytest.approx(HM.FINGER_COUPLING["index"], rel=0.02)


def test_grasp_point_and_palm_normal_mirror():
    np.testing.assert_allclose(HM.RIGHT_PALM_NORMAL, [0, 1, 0])
    np.testing.assert_allclose(HM.LEFT_PALM_NORMAL, [0, -1, 0])
    np.testing.assert_allclose(HM.LEFT_GRASP_POINT, HM.RIGHT_GRASP_POINT * [1, -1, 1])
    # The cube's near face lies on the palm face.
    assert HM.grasp_point("right", 0.06)[1] - 0.03 == pytest.approx(HM.PALM_HALF_SIZE[1])


def test_layouts_move_cube_target_and_resize_without_recompiling(models):
    m = models["pick_place"]
    d = mujoco.MjData(m)
    seen = []
    for seed in (0, 1, 2):
        lay = sample_layout("pick_place", seed)
        mujoco.mj_resetData(m, d)
        d.qpos[0] = -2.0  # the robot out of the way
        apply_layout(m, d, lay)
        mujoco.mj_forward(m, d)
        g, b = m.geom(OBJECT_GEOM).id, m.body(OBJECT_BODY).id
        np.testing.assert_allclose(d.xpos[b], lay.object_pos, atol=1e-12)
        np.testing.assert_allclose(m.geom_size[g], lay.object_edge / 2)
        assert m.body_mass[b] == pytest.approx(lay.object_mass)
        np.testing.assert_allclose(d.geom_xpos[m.geom(TARGET_GEOM).id][:2], lay.target_centre[:2])
        seen.append((tuple(d.xpos[b]), lay.object_edge))
        # The cube rests where it was put: 0.5 s of physics moves it by under a millimetre.
        mujoco.mj_step(m, d, nstep=100)
        assert np.linalg.norm(d.xpos[b] - lay.object_pos) < 1e-3
    assert len(set(seen)) == 3
    with pytest.raises(ValueError, match="layout is for"):
        apply_layout(m, d, sample_layout("squat_pick_place", 0))


def test_squat_layout_puts_the_cube_on_the_shelf(models):
    m = models["squat_pick_place"]
    d = mujoco.MjData(m)
    lay = sample_layout("squat_pick_place", 3)
    d.qpos[0] = -2.0
    apply_layout(m, d, lay)
    mujoco.mj_step(m, d, nstep=100)
    shelf = m.geom(SHELF_PREFIX).id
    top = d.geom_xpos[shelf][2] + m.geom_size[shelf][2]
    assert top == pytest.approx(lay.shelf.top_centre[2])
    assert d.xpos[m.body(OBJECT_BODY).id][2] == pytest.approx(top + lay.object_edge / 2, abs=2e-3)


def test_power_grasp_schedule_rotates_the_thumb_in_before_closing():
    idx = {name: i for i, name in enumerate(HAND_JOINT_NAMES)}
    at = {t: HM.power_grasp_closures("right", t) for t in (0.0, 0.15, 0.3, 0.5, 0.75, 1.0, 3.0)}
    assert at[0.0].max() == 0.0
    assert at[0.15][idx["right_hand_thumb_rotation"]] == pytest.approx(0.5)
    assert at[0.3][idx["right_hand_thumb_rotation"]] == 1.0 and at[0.5][idx["right_hand_index"]] == 0.0
    assert at[0.75][idx["right_hand_index"]] == pytest.approx(0.5) and at[0.75][idx["right_hand_thumb_bend"]] == pytest.approx(0.5)
    np.testing.assert_allclose(at[3.0][6:], 1.0)
    np.testing.assert_allclose(at[3.0][:6], 0.0)  # the other hand stays as given (open)
    left = HM.power_grasp_closures("left", 3.0, closures=np.full(12, 0.2))
    np.testing.assert_allclose(left[:6], 1.0)
    np.testing.assert_allclose(left[6:], 0.2)


def test_power_release_opens_the_fingers_before_the_thumb_rotates_out():
    idx = {name: i for i, name in enumerate(HAND_JOINT_NAMES)}
    rotation, index, bend = idx["right_hand_thumb_rotation"], idx["right_hand_index"], idx["right_hand_thumb_bend"]
    np.testing.assert_allclose(HM.power_release_closures("right", 0.0), HM.power_grasp_closures("right", HM.POWER_GRASP_DURATION_S))
    half_open = HM.power_release_closures("right", HM.POWER_RELEASE_OPEN_S / 2)
    assert half_open[index] == pytest.approx(0.5) and half_open[bend] == pytest.approx(0.5) and half_open[rotation] == 1.0
    turning = HM.power_release_closures("right", HM.POWER_RELEASE_THUMB_START_S)
    assert turning[index] < 0.2 and turning[rotation] == 1.0  # the thumb turns out only once the fingers are mostly open
    assert HM.power_release_closures("right", HM.POWER_RELEASE_OPEN_S)[index] == 0.0
    np.testing.assert_allclose(HM.power_release_closures("right", HM.POWER_RELEASE_DURATION_S), 0.0)


def test_refreshed_collision_trees_equal_the_compiled_ones(models):
    for task, m in models.items():
        compiled = m.bvh_aabb.copy()
        for body in range(m.nbody):
            refresh_body_bvh(m, body)
        np.testing.assert_allclose(m.bvh_aabb, compiled, atol=1e-12, err_msg=task)


@pytest.mark.parametrize("edge", [0.05, 0.06])
def test_a_resized_cube_rests_on_the_table_at_its_own_size(models, edge):
    """A cube larger than the compiled one used to sink by the difference and chatter (the mid phase culled the contact
    by its stale compiled box): 1.3 mm deep at 0.06 m/s for a 5.9 cm cube. A free cube, the robot left out of it."""
    m = models["pick_place"]
    d = mujoco.MjData(m)
    layout = dataclasses.replace(sample_layout("pick_place", 0), object_edge=edge)
    layout = dataclasses.replace(layout, object_pos=(*layout.object_pos[:2], layout.table.top_centre[2] + edge / 2))
    apply_layout(m, d, layout)
    j = m.joint("task_object_joint")
    qa, va = int(j.qposadr[0]), int(j.dofadr[0])
    speeds = []
    for step in range(200):
        mujoco.mj_step(m, d)
        d.qpos[: qa] = m.qpos0[: qa]  # hold the robot at its compiled pose, away from the table
        d.qvel[: va] = 0.0
        if step >= 100:
            speeds.append(np.linalg.norm(d.qvel[va : va + 3]))
    sink = layout.table.top_centre[2] + edge / 2 - d.qpos[qa + 2]
    assert 0.0 <= sink < 3e-4, sink  # measured 0.11 mm for both sizes
    assert max(speeds) < 5e-3, max(speeds)  # measured < 1 mm/s
