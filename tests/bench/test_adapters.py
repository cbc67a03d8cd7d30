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


HOLOSOMA_STARTS = 5  # clean start + jittered ones
HOLOSOMA_SPIN_S = 28.0  # the dance's first marginal moment: an aerial spin at ~29.3 s


@pytest.mark.slow
def test_holosoma_dances_its_full_motion_in_g1sim(holosoma_path):
    """Our simulation vs real sim2sim pipelines: holosoma's policy, trained elsewhere, dances in G1Sim.

    Every start must get through the first 28 s; at least one must finish the whole 135 s dance.
    The policy is marginal at an aerial spin near 29.3 s (both feet off the floor, 4.5 rad/s yaw) and
    again near 73 s: across every MuJoCo variant we tried (explicit PD, Euler, holosoma's own 2 ms step,
    frictionloss, friction and contact dimensions, no self-collision) about half the starts fall there.
    """
    import mujoco

    from omniclone.bench.adapters.holosoma import DANCE_FRAMES, HolosomaController

    c = HolosomaController(holosoma_path)
    sim = G1Sim(G1SimConfig(with_head=False))
    completed, falls = 0, []
    for start in range(HOLOSOMA_STARTS):
        state = sim.reset()
        if start:
            rng = np.random.default_rng(start)
            sim.data.qpos[7:] += rng.uniform(-0.005, 0.005, 29)
            mujoco.mj_forward(sim.model, sim.data)
            state = sim.state()
        c.reset(state)
        fell = None
        for k in range(DANCE_FRAMES - 1):
            sim.step(c.act(state).joint_targets)
            state = sim.state()
            if state.body_pos[ANCHOR_INDEX, 2] < 0.45:
                fell = (k + 1) / 50.0
                break
        if fell is None:
            completed += 1
        else:
            falls.append(fell)
    print(f"holosoma: {completed}/{HOLOSOMA_STARTS} full dances; falls at {falls} s")
    assert all(t > HOLOSOMA_SPIN_S for t in falls), falls
    assert completed >= 1
