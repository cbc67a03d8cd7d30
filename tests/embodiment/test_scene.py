"""Our MjSpec-built scene against mjlab's compiled G1 scene, and what it adds (head, camera, IMU)."""

import mujoco
import numpy as np
import pytest

from omniclone.embodiment import JOINT_NAMES, KD, KP, EFFORT_LIMIT
from omniclone.embodiment import head as H
from omniclone.embodiment.scene import SceneOptions, build_g1_model


@pytest.fixture(scope="module")
def ours():
    return build_g1_model(SceneOptions(with_head=False))


def test_actuators_are_in_sdk_order_with_mjlab_gains(ours, mjlab_g1_model):
    theirs = mjlab_g1_model
    assert ours.nu == 29
    for i, joint in enumerate(JOINT_NAMES):
        assert ours.joint(ours.actuator_trnid[i, 0]).name == joint
        j = theirs.actuator(f"robot/{joint}").id
        np.testing.assert_allclose(ours.actuator_gainprm[i, :3], theirs.actuator_gainprm[j, :3], rtol=1e-8)
        np.testing.assert_allclose(ours.actuator_biasprm[i, :3], theirs.actuator_biasprm[j, :3], rtol=1e-8)
        np.testing.assert_allclose(ours.actuator_forcerange[i], theirs.actuator_forcerange[j])
        assert ours.actuator_forcelimited[i] == theirs.actuator_forcelimited[j] == 1
        assert ours.actuator_ctrllimited[i] == theirs.actuator_ctrllimited[j] == 0
        assert ours.actuator_gainprm[i, 0] == pytest.approx(KP[i])
        assert -ours.actuator_biasprm[i, 2] == pytest.approx(KD[i])
        assert ours.actuator_forcerange[i, 1] == pytest.approx(EFFORT_LIMIT[i])
        jo, jt = ours.joint(joint), theirs.joint(f"robot/{joint}")
        assert ours.dof_armature[jo.dofadr[0]] == pytest.approx(theirs.dof_armature[jt.dofadr[0]], rel=1e-12)
        assert ours.dof_damping[jo.dofadr[0]] == theirs.dof_damping[jt.dofadr[0]]
        assert ours.dof_frictionloss[jo.dofadr[0]] == theirs.dof_frictionloss[jt.dofadr[0]]


def test_solver_options_equal_mjlab_tracking(ours, mjlab_g1_model):
    a, b = ours.opt, mjlab_g1_model.opt
    for field in ("timestep", "integrator", "cone", "solver", "iterations", "ls_iterations", "tolerance", "ls_tolerance", "impratio", "jacobian"):
        assert getattr(a, field) == getattr(b, field), field
    np.testing.assert_allclose(a.gravity, b.gravity)
    assert a.timestep == 0.005


def test_collision_policy_equals_mjlab(ours, mjlab_g1_model):
    theirs = mjlab_g1_model
    colliding = [ours.geom(i).name for i in range(ours.ngeom) if ours.geom_contype[i] or ours.geom_conaffinity[i]]
    colliding_theirs = [theirs.geom(i).name.removeprefix("robot/") for i in range(theirs.ngeom) if theirs.geom_contype[i] or theirs.geom_conaffinity[i]]
    assert sorted(n for n in colliding if n != "floor") == sorted(n for n in colliding_theirs if n != "terrain")
    for name in colliding:
        other = "terrain" if name == "floor" else f"robot/{name}"
        g, t = ours.geom(name), theirs.geom(other)
        for field in ("contype", "conaffinity", "condim", "priority", "friction", "solref", "solimp", "margin", "gap", "size", "pos", "quat"):
            np.testing.assert_allclose(getattr(g, field), getattr(t, field), err_msg=f"{name}.{field}")


def test_inertias_are_mjlab_and_decimated_visuals_change_no_mass(ours, mjlab_g1_model):
    full = build_g1_model(SceneOptions(with_head=False, visual_mesh_fraction=None))
    for b in range(1, ours.nbody):
        name = ours.body(b).name
        t = mjlab_g1_model.body(f"robot/{name}")
        assert ours.body_mass[b] == pytest.approx(t.mass[0]), name
        np.testing.assert_allclose(ours.body_inertia[b], t.inertia, rtol=1e-9, err_msg=name)
        np.testing.assert_allclose(full.body_inertia[b], ours.body_inertia[b], rtol=1e-12, err_msg=name)
    assert ours.mesh_face.shape[0] < 0.25 * full.mesh_face.shape[0]


def test_head_has_two_position_joints_outside_the_29_and_a_d455_camera():
    m = build_g1_model(SceneOptions(with_head=True))
    assert m.nu == 31
    for name, lo, hi in zip(H.HEAD_JOINT_NAMES, H.HEAD_LOWER, H.HEAD_UPPER):
        np.testing.assert_allclose(m.joint(name).range, [lo, hi])
        assert m.body(m.joint(name).bodyid[0]).name.startswith("head_")
    np.testing.assert_allclose(np.degrees([H.HEAD_LOWER[0], H.HEAD_UPPER[0]]), [-50, 50])
    np.testing.assert_allclose(np.degrees([H.HEAD_LOWER[1], H.HEAD_UPPER[1]]), [-90, 22.7])
    cam = m.camera(H.HEAD_CAMERA_NAME)
    assert m.body(cam.bodyid[0]).name == "head_pitch_link"
    assert cam.fovy[0] == H.HEAD_CAMERA_FOVY_DEG
    # The first 29 actuators are still the body joints, in SDK order.
    assert [m.joint(m.actuator_trnid[i, 0]).name for i in range(29)] == list(JOINT_NAMES)
    total_head_mass = sum(m.body_mass[m.body(n).id] for n in ("head_yaw_link", "head_pitch_link"))
    assert 0.1 < total_head_mass < 0.5
    assert m.sensor("imu_quat").type == mujoco.mjtSensor.mjSENS_FRAMEQUAT
