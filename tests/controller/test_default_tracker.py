"""The shipped default tracker: a student ONNX inside the package that loads, checks out and drives G1Sim."""

import numpy as np

from omniclone.controller.base import Controller
from omniclone.controller.export import read_metadata
from omniclone.controller.tracker import TrackerController, default_tracker, default_tracker_path
from omniclone.sim import G1Sim, G1SimConfig
from tests.helpers import swaying_clip


def test_the_default_tracker_is_a_small_student_inside_the_package():
    path = default_tracker_path()
    assert path.is_file() and path.stat().st_size < 5_000_000  # the project's file-size check
    meta = read_metadata(path)
    assert meta["kind"] == "student" and meta["architecture"] == "transformer" and meta["weights"] == "int8"
    training = meta["training"]
    samples = training["samples"] + training.get("distillation", {}).get("samples", 0)  # DAgger, then PPO fine-tuning
    assert training["motion"] == "recipes/tracker/cpu.yaml" and "twist2" in training["teacher"] and samples > 1_000_000
    assert meta["actuation"]["name"] == "twist2"  # the student runs in its teacher's actuation model


def test_the_default_trackers_weight_matrices_are_stored_as_int8():
    import onnx
    from onnx import numpy_helper

    proto = onnx.load(str(default_tracker_path()))
    inits = {i.name: numpy_helper.to_array(i) for i in proto.graph.initializer}
    dq = [n for n in proto.graph.node if n.op_type == "DequantizeLinear"]
    assert len(dq) >= 8 and all(inits[n.input[0]].dtype == np.int8 and inits[n.input[1]].ndim == 1 for n in dq)
    int8_bytes = sum(inits[n.input[0]].nbytes for n in dq)
    assert int8_bytes > 0.95 * sum(a.nbytes for a in inits.values())  # the rest (biases, norms, statistics) is small


def test_default_tracker_runs_at_50_hz_in_g1sim():
    controller = default_tracker()
    assert isinstance(controller, TrackerController) and isinstance(controller, Controller)
    clip = swaying_clip(seconds=1.0)
    sim = G1Sim(G1SimConfig(with_head=False, actuation=controller.actuation))
    state = sim.reset(clip.frame(0))
    controller.reset(state, [clip.frame(0)])
    for i in range(10):
        window = [clip.frame(min(i + k, clip.num_frames - 1), with_bodies=False) for k in range(controller.horizon + 1)]
        action = controller.act(state, window)
        assert np.all(np.isfinite(action.joint_targets))
        sim.step(action.joint_targets)
        state = sim.state()
    assert controller.bad_outputs == 0 and state.root_pos[2] > 0.5


def test_cached_window_packing_gives_the_uncached_observation_as_the_window_slides():
    """TrackerController packs each frame once and reuses it while the window slides: same values as packing afresh."""
    from omniclone.controller.observations import observation_from_state

    controller = default_tracker()
    clip = swaying_clip(seconds=2.0, yaw_rate=0.4)
    sim = G1Sim(G1SimConfig(with_head=False))
    state = sim.reset(clip.frame(0))
    frames = [clip.frame(k, with_bodies=k % 2 == 0) for k in range(len(clip.joint_pos))]  # some sent with link poses, some not
    controller.reset(state, frames[: controller.horizon + 1])
    for k in range(40):
        window = frames[k : k + controller.horizon + 1]
        cached = controller.observation(state, window)
        fresh = observation_from_state(controller.layout, state, window, controller._last_action)
        np.testing.assert_array_equal(cached, fresh)
        sim.step(controller.act(state, window).joint_targets)
        state = sim.state()
