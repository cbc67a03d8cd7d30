"""External policies in our simulation: TWIST2's observation and behaviour, holosoma's full dance.

Both need ../shared/data (skipped with a reason when it is absent)."""

import numpy as np
import pytest

from omniclone.embodiment import ANCHOR_INDEX, DEFAULT_JOINT_POS
from omniclone.motion import load_motion
from omniclone.sim import G1Sim, G1SimConfig


def _baseline(shared_data, name: str):
    path = shared_data / "baselines" / name
    if not path.is_file():
        pytest.skip(f"{name} not in {path.parent}")
    return path


@pytest.fixture(scope="module")
def twist2_path(shared_data):
    return _baseline(shared_data, "twist2_1017_20k.onnx")


@pytest.fixture(scope="module")
def holosoma_path(shared_data):
    return _baseline(shared_data, "fastsac_g1_29dof_dancing.onnx")


def test_twist2_tables_follow_its_deployment_spec():
    from omniclone.bench.adapters import twist2 as T

    assert T.OBS_SIZE == 1432
    np.testing.assert_array_equal(T.TWIST2_DEFAULT_JOINT_POS[:6], [-0.2, 0, 0, 0.4, -0.2, 0])
    np.testing.assert_array_equal(T.TWIST2_DEFAULT_JOINT_POS[15:22], [0, 0.4, 0, 1.2, 0, 0, 0])
    np.testing.assert_array_equal(T.TWIST2_DEFAULT_JOINT_POS[22:29], [0, -0.4, 0, 1.2, 0, 0, 0])
    np.testing.assert_array_equal(T.TWIST2_KP[:6], [100, 100, 100, 150, 40, 40])
    np.testing.assert_array_equal(T.TWIST2_KD[22:29], [5, 5, 5, 5, 0.2, 0.2, 0.2])
    model = T.twist2_model()
    assert model.opt.timestep == pytest.approx(0.001)
    assert model.actuator_forcerange[3, 1] == pytest.approx(150.0)  # knee torque clipped to its kp number
    assert model.actuator_gainprm[15, 0] == pytest.approx(40.0)


def test_twist2_observation_layout(twist2_path):
    from omniclone.bench.adapters.twist2 import CUR_SIZE, MIMIC_SIZE, TWIST2_DEFAULT_JOINT_POS, Twist2Controller, twist2_model

    clip = load_motion(twist2_path.parents[1] / "lafan1_g1" / "walk1_subject1.csv", fps=50).time_slice(10, 11)
    sim = G1Sim(G1SimConfig(with_head=False, decimation=20), model=twist2_model())
    c = Twist2Controller(twist2_path)
    state = sim.reset(clip.frame(0))
    window = [clip.frame(0), clip.frame(1)]
    c.reset(state, window)
    first = c.observation(state, window)
    assert first.shape == (1432,)
    np.testing.assert_array_equal(first[CUR_SIZE : CUR_SIZE * 11], 0.0)  # zero-initialised history
    np.testing.assert_allclose(first[-MIMIC_SIZE:], first[:MIMIC_SIZE])  # mimic repeated at the end
    np.testing.assert_allclose(first[MIMIC_SIZE - 29 : MIMIC_SIZE], clip.joint_pos[1])  # the frame one step ahead
    proprio = first[MIMIC_SIZE:CUR_SIZE]
    qdot = proprio[5 + 29 : 5 + 58]
    assert np.all(qdot[[4, 5, 10, 11]] == 0.0)  # ankle velocities zeroed
    np.testing.assert_allclose(proprio[5:34], state.joint_pos - TWIST2_DEFAULT_JOINT_POS)
    second = c.observation(state, window)
    np.testing.assert_allclose(second[CUR_SIZE * 10 : CUR_SIZE * 11], first[:CUR_SIZE])  # newest history slot = last cur


def test_twist2_walks_a_lafan_walk_without_falling(twist2_path):
    from omniclone.bench.adapters.twist2 import DECIMATION, Twist2Controller, twist2_model

    clip = load_motion(twist2_path.parents[1] / "lafan1_g1" / "walk1_subject1.csv", fps=50).time_slice(10, 18)
    sim = G1Sim(G1SimConfig(with_head=False, decimation=DECIMATION), model=twist2_model())
    c = Twist2Controller(twist2_path)
    state = sim.reset(clip.frame(0))
    frames = [clip.frame(i, with_bodies=False) for i in range(clip.num_frames)]
    c.reset(state, frames[:2])
    errors = []
    for k in range(clip.num_frames - 1):
        state_frames = frames[k : k + 2]
        sim.step(c.act(state, state_frames).joint_targets)
        state = sim.state()
        errors.append(np.abs(state.joint_pos - clip.joint_pos[k + 1]).mean())
        assert abs(state.body_pos[ANCHOR_INDEX, 2] - clip.body_pos[k + 1, ANCHOR_INDEX, 2]) < 0.25, f"fell at {k / 50:.2f} s"
    assert np.mean(errors) < 0.12  # the README measured ~0.08 rad over 20 s


def test_holosoma_checks_its_gains_against_ours(holosoma_path):
    from omniclone.bench.adapters.holosoma import HolosomaController

    c = HolosomaController(holosoma_path)
    ref0 = c.reference(0)
    np.testing.assert_allclose(ref0.joint_pos, DEFAULT_JOINT_POS, atol=1e-6)  # frame 0 is the default pose
    np.testing.assert_allclose(c.default[:6], [-0.312, 0, 0, 0.669, -0.363, 0])


def test_holosoma_model_is_mjlab_scene_with_explicit_pd_and_friction_1():
    import mujoco

    from omniclone.bench.adapters.holosoma import HOLOSOMA_FOOT_FRICTION, holosoma_model
    from omniclone.embodiment.scene import SceneOptions, build_g1_model

    ours, mjlab = holosoma_model(), build_g1_model(SceneOptions(with_head=False, with_floor_texture=False))
    assert ours.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert mjlab.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert not ours.dof_damping.any()  # nothing for Euler to treat implicitly: position actuators = explicit PD
    foot = np.array(["_foot" in (ours.geom(g).name or "") and ours.geom(g).name.endswith("_collision") for g in range(ours.ngeom)])
    assert foot.sum() == 14
    np.testing.assert_array_equal(ours.geom_friction[foot, 0], HOLOSOMA_FOOT_FRICTION)
    np.testing.assert_array_equal(mjlab.geom_friction[foot, 0], 0.6)
    np.testing.assert_array_equal(ours.geom_friction[~foot], mjlab.geom_friction[~foot])
    for field in ("body_mass", "body_inertia", "dof_armature", "actuator_gainprm", "actuator_biasprm", "actuator_forcerange", "geom_condim", "geom_contype"):
        np.testing.assert_array_equal(getattr(ours, field), getattr(mjlab, field), err_msg=field)
    assert (ours.opt.timestep, ours.opt.iterations) == (mjlab.opt.timestep, mjlab.opt.iterations)


def test_holosoma_observation_matches_mujoco_arrays(holosoma_path):
    """The 154 values re-derived straight from MuJoCo's arrays and the graph (no RobotState, no omniclone rotations)."""
    import mujoco

    from omniclone.bench.adapters.holosoma import HolosomaController, holosoma_model
    from omniclone.bench.adapters.onnx_session import onnx_metadata

    c = HolosomaController(holosoma_path)
    sim = G1Sim(G1SimConfig(with_head=False), model=holosoma_model())
    m, d = sim.model, sim.data
    state = sim.reset()
    torso_id = m.body("torso_link").id
    torso0 = d.xquat[torso_id].copy()
    c.reset(state)
    for _ in range(60):  # 1.2 s into the dance: moving and turning, off the default pose
        sim.step(c.act(state).joint_targets)
        state = sim.state()
    mujoco.mj_forward(m, d)
    names = [o.name for o in c.session.get_outputs()]
    k = c.step_index
    out = dict(zip(names, c.session.run(None, {"obs": np.zeros((1, 154), np.float32), "time_step": np.array([[k]], np.float32)})))
    ref0 = dict(zip(names, c.session.run(None, {"obs": np.zeros((1, 154), np.float32), "time_step": np.array([[0]], np.float32)})))

    def wxyz(xyzw):
        return xyzw[0].astype(np.float64)[[3, 0, 1, 2]]

    def without_yaw_of(q, q0):
        yaw = np.arctan2(2 * (q0[0] * q0[3] + q0[1] * q0[2]), 1 - 2 * (q0[2] ** 2 + q0[3] ** 2))
        r = np.zeros(4)
        mujoco.mju_mulQuat(r, np.array([np.cos(yaw / 2), 0, 0, -np.sin(yaw / 2)]), q)
        return r

    robot = without_yaw_of(d.xquat[torso_id], torso0)
    ref = without_yaw_of(wxyz(out["ref_quat_xyzw"]), wxyz(ref0["ref_quat_xyzw"]))
    conj, rel, R = np.zeros(4), np.zeros(4), np.zeros(9)
    mujoco.mju_negQuat(conj, robot)
    mujoco.mju_mulQuat(rel, conj, ref)
    mujoco.mju_quat2Mat(R, rel)
    joints = [m.joint(n) for n in onnx_metadata(c.session)["dof_names"]]
    gyro = m.sensor("imu_ang_vel")
    expected = np.concatenate(
        [
            c._last_action,
            d.sensordata[gyro.adr[0] : gyro.adr[0] + 3],
            np.array([d.qpos[j.qposadr[0]] for j in joints]) - DEFAULT_JOINT_POS,
            np.array([d.qvel[j.dofadr[0]] for j in joints]),
            out["joint_pos"][0],
            out["joint_vel"][0],
            R[[0, 1, 3, 4, 6, 7]],
        ]
    )
    np.testing.assert_allclose(c.observation(state, c.reference(k)), expected, atol=1e-6)


HOLOSOMA_SPIN_S = 28.0  # the dance's first marginal moment: an aerial spin (both feet off the floor, 4.5 rad/s yaw) at ~29.3 s
HOLOSOMA_PAST_SPIN_S = 31.0
HOLOSOMA_FULL_STARTS = 3  # the clean start + 2 jittered: the whole dance
HOLOSOMA_SPIN_STARTS = 10  # 10 more jittered starts, run through the spin only
HOLOSOMA_JITTER = 0.005  # rad, uniform on every joint


def _holosoma_dance(controller, sim, start: int, seconds: float) -> float | None:
    """Fall time (torso below 0.45 m) from start `start` (0 = clean, else seeded joint jitter), or None."""
    import mujoco

    from omniclone.bench.adapters.holosoma import DANCE_FRAMES

    state = sim.reset()
    if start:
        sim.data.qpos[7:] += np.random.default_rng(start).uniform(-HOLOSOMA_JITTER, HOLOSOMA_JITTER, 29)
        mujoco.mj_forward(sim.model, sim.data)
        state = sim.state()
    controller.reset(state)
    for k in range(min(DANCE_FRAMES - 1, int(round(seconds * 50)))):
        sim.step(controller.act(state).joint_targets)
        state = sim.state()
        if state.body_pos[ANCHOR_INDEX, 2] < 0.45:
            return (k + 1) / 50.0
    return None


@pytest.mark.slow
def test_holosoma_dances_its_full_motion_in_g1sim(holosoma_path):
    """Our simulation vs real sim2sim pipelines: holosoma's policy, trained in Isaac Sim, dances in G1Sim.

    In holosoma's conventions (`holosoma_model()`: explicit PD, foot friction 1.0) our pipeline
    completes the 135 s dance from 37 of 41 starts, the plain-MuJoCo harness of the README's check 38
    of 41 (benchmarks/holosoma_reference.py); every fall is at the aerial spin near 29.3 s. Each
    start's outcome there is chaotic (1e-7 rad changes flip it), so the test judges most of several
    starts: no fall before the spin, 2 of 3 whole dances, 10 of 13 starts through the spin. In mjlab's
    scene only about half get through it, and any fall is after 28 s.
    """
    from omniclone.bench.adapters.holosoma import HolosomaController, holosoma_model

    c = HolosomaController(holosoma_path)
    sim = G1Sim(G1SimConfig(with_head=False), model=holosoma_model())
    full = [_holosoma_dance(c, sim, start, 1e9) for start in range(HOLOSOMA_FULL_STARTS)]
    spin = [_holosoma_dance(c, sim, start, HOLOSOMA_PAST_SPIN_S) for start in range(HOLOSOMA_FULL_STARTS, HOLOSOMA_FULL_STARTS + HOLOSOMA_SPIN_STARTS)]
    falls = [t for t in full + spin if t is not None]
    print(f"holosoma: {full.count(None)}/{len(full)} full dances, {(full + spin).count(None)}/{len(full + spin)} through the spin; falls at {falls} s")
    assert all(t > HOLOSOMA_SPIN_S for t in falls), falls
    assert full.count(None) >= 2, full
    assert (full + spin).count(None) >= 10, falls


def test_holosoma_in_mjlab_scene_holds_until_the_spin(holosoma_path):
    """In G1Sim's default scene (mjlab's, with the deployed robot's head) the policy dances the first 28 s."""
    from omniclone.bench.adapters.holosoma import HolosomaController

    c = HolosomaController(holosoma_path)
    assert _holosoma_dance(c, G1Sim(), 0, HOLOSOMA_SPIN_S) is None
