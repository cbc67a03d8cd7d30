"""The actuation model: validation, metadata round trip, and MuJoCo set up from it."""

import numpy as np
import pytest

from omniclone.embodiment.actuation import MJLAB_ACTUATION, ActuationModel, actuation_of, configure_model
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, EFFORT_LIMIT, JOINT_NAMES, KD, KP
from omniclone.embodiment.scene import SceneOptions, build_g1_model
from omniclone.sim import G1Sim, G1SimConfig


def _model(**kw) -> ActuationModel:
    base = dict(name="t", kp=np.full(29, 50.0), kd=np.full(29, 2.0), default_joint_pos=np.zeros(29), action_scale=0.5, torque_limit=np.full(29, 40.0))
    base.update(kw)
    return ActuationModel(**base)


def test_mjlab_actuation_is_the_embodiments_own_facts():
    np.testing.assert_array_equal(MJLAB_ACTUATION.kp, KP)
    np.testing.assert_array_equal(MJLAB_ACTUATION.kd, KD)
    np.testing.assert_array_equal(MJLAB_ACTUATION.default_joint_pos, DEFAULT_JOINT_POS)
    np.testing.assert_array_equal(MJLAB_ACTUATION.torque_limit, EFFORT_LIMIT)
    assert MJLAB_ACTUATION.physics_dt == 0.005 and MJLAB_ACTUATION.decimation == 4 and MJLAB_ACTUATION.damping == "implicit"


def test_bad_models_are_refused_with_the_field_named():
    with pytest.raises(ValueError, match="kp has 3 values, expected 29"):
        _model(kp=np.ones(3))
    with pytest.raises(ValueError, match="damping 'soft'"):
        _model(damping="soft")
    with pytest.raises(ValueError, match="the policy period is 0.02"):
        _model(physics_dt=0.005, decimation=5)
    with pytest.raises(ValueError, match="torque limits > 0"):
        _model(torque_limit=np.zeros(29))


def test_targets_clip_then_scale_for_numpy_and_torch():
    import torch

    m = _model(default_joint_pos=np.full(29, 0.1), action_clip=2.0)
    a = np.linspace(-5, 5, 29)
    expected = 0.1 + 0.5 * np.clip(a, -2, 2)
    np.testing.assert_allclose(m.targets(a), expected)
    np.testing.assert_allclose(m.targets(torch.tensor(a)).numpy(), expected)


def test_metadata_round_trip_keeps_every_field():
    m = _model(physics_dt=0.001, decimation=20, damping="explicit", action_clip=10.0)
    back = ActuationModel.from_metadata(m.to_metadata())
    assert back.same_as(m) and back.name == "t" and not back.same_as(MJLAB_ACTUATION)
    meta = m.to_metadata()
    del meta["kd"]
    with pytest.raises(ValueError, match=r"actuation lacks \['kd'\]"):
        ActuationModel.from_metadata(meta, source="x.onnx")
    meta = m.to_metadata()
    meta["joint_names"] = list(reversed(JOINT_NAMES))
    with pytest.raises(ValueError, match="joint_names differ"):
        ActuationModel.from_metadata(meta)


def test_configure_model_sets_gains_limits_step_and_integrator():
    import mujoco

    m = _model(physics_dt=0.001, decimation=20, damping="explicit")
    model = configure_model(build_g1_model(SceneOptions(with_head=False)), m)
    ids = [model.actuator(n).id for n in JOINT_NAMES]
    np.testing.assert_allclose(model.actuator_gainprm[ids, 0], 50.0)
    np.testing.assert_allclose(model.actuator_biasprm[ids, 1], -50.0)
    np.testing.assert_allclose(model.actuator_biasprm[ids, 2], -2.0)
    np.testing.assert_allclose(model.actuator_forcerange[ids], [[-40.0, 40.0]] * 29)
    assert model.opt.timestep == pytest.approx(0.001) and model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER


def test_g1sim_runs_a_controllers_actuation_model():
    m = _model(physics_dt=0.0025, decimation=8)
    sim = G1Sim(G1SimConfig(with_head=False, actuation=m))
    assert sim.physics_dt == pytest.approx(0.0025) and sim.decimation == 8 and sim.control_dt == pytest.approx(0.02)
    assert sim.actuation is m
    t0 = sim.time
    sim.step(DEFAULT_JOINT_POS)
    assert sim.time - t0 == pytest.approx(0.02)
    sim.step(DEFAULT_JOINT_POS + 1.0)  # far targets: the torque is clipped to the model's limit
    assert np.all(np.abs(sim.state().joint_torque) <= 40.0 + 1e-9)


def test_actuation_of_a_controller_without_one_is_the_embodiments():
    class Bare:
        horizon = 0

    assert actuation_of(Bare()) is MJLAB_ACTUATION
    bare = Bare()
    bare.actuation = _model()
    assert actuation_of(bare) is bare.actuation
