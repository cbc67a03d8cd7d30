"""Tracker networks, ONNX export with metadata, the onnxruntime policy and the 50 Hz TrackerController."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
from tensordict import TensorDict  # noqa: E402

from omniclone.controller.export import export_policy_onnx, policy_metadata, read_metadata  # noqa: E402
from omniclone.controller.models import STUDENT_SPEC, TEACHER_SPEC, TokenTransformer, TransformerModel, count_parameters  # noqa: E402
from omniclone.controller.observations import layout_for  # noqa: E402
from omniclone.controller.onnx_policy import OnnxPolicy, PolicyMetadataError  # noqa: E402
from omniclone.controller.tracker import TrackerController  # noqa: E402
from omniclone.embodiment import ACTION_SCALE, DEFAULT_JOINT_POS, JOINT_NAMES  # noqa: E402
from omniclone.sim import G1Sim, G1SimConfig  # noqa: E402
from tests.helpers import swaying_clip  # noqa: E402


def _model(kind: str, arch: str = "transformer", seed: int = 0):
    from rsl_rl.models import MLPModel

    layout = layout_for(kind)
    torch.manual_seed(seed)
    obs = TensorDict({kind: torch.randn(64, layout.size)}, batch_size=[64])
    dist = {"class_name": "GaussianDistribution", "init_std": 0.5, "std_type": "scalar"}
    if arch == "mlp":
        model = MLPModel(obs, {kind: [kind]}, kind, 29, hidden_dims=(512, 256, 128), obs_normalization=True, distribution_cfg=dist)
    else:
        spec = TEACHER_SPEC if kind == "teacher" else STUDENT_SPEC
        model = TransformerModel(obs, {kind: [kind]}, kind, 29, token_sizes=layout.token_sizes, d_model=spec.d_model, ffn_dim=spec.ffn_dim,
                                 num_heads=spec.num_heads, num_layers=spec.num_layers, hidden_dims=spec.head_dims, obs_normalization=True, distribution_cfg=dist)
    model.update_normalization(obs)
    model.eval()
    return model, layout


def test_paper_sizes_of_teacher_and_student():
    t, _ = _model("teacher")
    s, _ = _model("student")
    assert len(t.mlp.projections) == 4 and t.mlp.projections[0].out_features == 256
    assert t.mlp.layers[0].ffn[0].out_features == 512 and t.mlp.layers[0].num_heads == 4
    assert len(s.mlp.projections) == 2 and s.mlp.projections[0].out_features == 512
    assert s.mlp.layers[0].ffn[0].out_features == 1024 and s.mlp.layers[0].num_heads == 4
    assert 2e6 < count_parameters(s) < 4e6


def test_token_transformer_rejects_a_layout_that_does_not_fit_the_observations():
    with pytest.raises(ValueError, match="token sizes"):
        TransformerModel(TensorDict({"s": torch.zeros(2, 10)}, batch_size=[2]), {"s": ["s"]}, "s", 29, token_sizes=(4, 5))
    net = TokenTransformer((3, 7), 5, STUDENT_SPEC)
    assert net(torch.randn(4, 10)).shape == (4, 5)


@pytest.mark.parametrize("kind,arch", [("student", "transformer"), ("teacher", "transformer"), ("student", "mlp")])
def test_onnx_export_matches_torch(tmp_path, kind, arch):
    model, layout = _model(kind, arch)
    x = torch.randn(8, layout.size) * 2.0
    with torch.no_grad():
        expect = model(TensorDict({kind: x}, batch_size=[8])).numpy()
    path = export_policy_onnx(model, tmp_path / "p.onnx", policy_metadata(layout, arch))
    policy = OnnxPolicy(path)
    got = policy(x.numpy())
    assert np.abs(expect).max() > 1e-2
    np.testing.assert_allclose(got, expect, atol=1e-5)
    assert policy(x[0].numpy()).shape == (29,)
    meta = read_metadata(path)
    assert meta["kind"] == kind and meta["architecture"] == arch and meta["future_offsets"] == [0, 1, 2, 4, 8]
    assert tuple(meta["joint_names"]) == JOINT_NAMES and np.allclose(meta["action_scale"], ACTION_SCALE)
    assert [n for n, _ in meta["observation_tokens"]] == [n for n, _ in layout.tokens] and meta["policy_hz"] == 50.0


def test_fp16_weights_halve_the_file_and_stay_close(tmp_path):
    model, layout = _model("student")
    full = export_policy_onnx(model, tmp_path / "f.onnx", policy_metadata(layout, "transformer"))
    half = export_policy_onnx(model, tmp_path / "h.onnx", policy_metadata(layout, "transformer"), fp16_weights=True)
    assert half.stat().st_size < 0.55 * full.stat().st_size
    x = np.random.default_rng(0).normal(size=(4, layout.size)).astype(np.float32)
    a, b = OnnxPolicy(full)(x), OnnxPolicy(half)(x)
    assert np.abs(a - b).max() < 2e-2 * max(1.0, np.abs(a).max())
    assert read_metadata(half)["weights"] == "float16"


def test_policy_files_for_another_robot_are_refused(tmp_path):
    model, layout = _model("student")
    meta = policy_metadata(layout, "transformer", {"joint_names": list(reversed(JOINT_NAMES))})
    path = export_policy_onnx(model, tmp_path / "bad.onnx", meta)
    with pytest.raises(PolicyMetadataError, match="joint_names"):
        OnnxPolicy(path)
    with pytest.raises(FileNotFoundError):
        OnnxPolicy(tmp_path / "missing.onnx")


def test_tracker_controller_turns_actions_into_pd_targets_and_holds_on_bad_output(tmp_path):
    model, layout = _model("student")
    controller = TrackerController(export_policy_onnx(model, tmp_path / "s.onnx", policy_metadata(layout, "transformer")))
    clip = swaying_clip()
    state = G1Sim(G1SimConfig(with_head=False)).reset(clip.frame(0))
    window = [clip.frame(i) for i in range(controller.horizon + 1)]
    controller.reset(state, window)
    out = controller.act(state, window)
    np.testing.assert_allclose(out.joint_targets, DEFAULT_JOINT_POS + ACTION_SCALE * out.raw_action, atol=1e-12)
    good = out.joint_targets.copy()
    real_policy = controller.policy
    controller.policy = lambda obs: np.full(29, np.nan, dtype=np.float32)
    held = controller.act(state, window)
    np.testing.assert_allclose(held.joint_targets, good)
    assert controller.bad_outputs == 1
    controller.policy = real_policy
