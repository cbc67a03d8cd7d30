"""Tracker networks, ONNX export with metadata, the onnxruntime policy and the 50 Hz TrackerController."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
from tensordict import TensorDict  # noqa: E402

from omniclone.controller.export import convert_weight_storage, export_policy_onnx, policy_metadata, quantize_per_channel, read_metadata  # noqa: E402
from omniclone.controller.models import STUDENT_SPEC, TEACHER_SPEC, TokenTransformer, TransformerModel, count_parameters  # noqa: E402
from omniclone.controller.observations import layout_for  # noqa: E402
from omniclone.controller.onnx_policy import OnnxPolicy, PolicyMetadataError, policy_session_options  # noqa: E402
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
    half = export_policy_onnx(model, tmp_path / "h.onnx", policy_metadata(layout, "transformer"), weights="float16")
    assert half.stat().st_size < 0.55 * full.stat().st_size
    x = np.random.default_rng(0).normal(size=(4, layout.size)).astype(np.float32)
    a, b = OnnxPolicy(full)(x), OnnxPolicy(half)(x)
    assert np.abs(a - b).max() < 2e-2 * max(1.0, np.abs(a).max())
    assert read_metadata(half)["weights"] == "float16" and read_metadata(full)["weights"] == "float32"


def _graph(path):
    import onnx

    return onnx.load(str(path))


def _weight_uses(proto) -> dict[str, tuple[str, int]]:
    """Tensor name -> (op, transB) of the MatMul/Gemm that takes it as its weight input."""
    from onnx import helper

    uses = {}
    for node in proto.graph.node:
        if node.op_type in ("MatMul", "Gemm"):
            trans_b = next((helper.get_attribute_value(a) for a in node.attribute if a.name == "transB"), 0)
            uses[node.input[1]] = (node.op_type, trans_b)
    return uses


@pytest.mark.parametrize("kind,arch", [("student", "transformer"), ("student", "mlp")])
def test_int8_weights_quarter_the_file_and_stay_close_to_float32(tmp_path, kind, arch):
    from onnx import numpy_helper

    model, layout = _model(kind, arch)
    full = export_policy_onnx(model, tmp_path / "f.onnx", policy_metadata(layout, arch))
    small = export_policy_onnx(model, tmp_path / "q.onnx", policy_metadata(layout, arch), weights="int8")
    assert small.stat().st_size < 0.3 * full.stat().st_size
    assert read_metadata(small)["weights"] == "int8"
    # every large MatMul/Gemm weight is int8 behind a DequantizeLinear along its output-channel axis
    proto = _graph(small)
    inits = {i.name: numpy_helper.to_array(i) for i in proto.graph.initializer}
    uses = _weight_uses(proto)
    stored_by = {n.output[0]: n for n in proto.graph.node if n.op_type in ("DequantizeLinear", "Cast") and n.input[0] in inits}
    dq = {name: node for name, node in stored_by.items() if node.op_type == "DequantizeLinear"}
    weights = [name for name in uses if name in stored_by or name in inits]  # attention's MatMuls take activations
    assert all(name in stored_by for name in weights)  # none left in float32
    big = [name for name in weights if inits[stored_by[name].input[0]].size >= 4096]
    assert sorted(big) == sorted(dq) and len(dq) == (3 if arch == "mlp" else 8)  # the 29 x 128 output layer stays float16
    for name in big:
        node = dq[name]
        q, scale = inits[node.input[0]], inits[node.input[1]]
        op, trans_b = uses[name]
        axis = next(a.i for a in node.attribute if a.name == "axis")
        assert axis == (0 if op == "Gemm" and trans_b else 1)  # the output features of x @ W or x @ W^T
        assert q.dtype == np.int8 and scale.dtype == np.float32 and scale.shape == (q.shape[axis],) and len(node.input) == 2
        assert np.abs(q).max(axis=1 - axis).min() == 127  # symmetric: each channel's largest weight lands on +-127
    # Rounding moves each weight by at most 1/254 of its channel's largest; random-init policies come out
    # 0.5-0.8 % of max |action| away from float32 (fp16: ~0.05 %). 2 % leaves room across seeds, not for a broken scale.
    x = np.random.default_rng(0).normal(size=(256, layout.size)).astype(np.float32) * 2.0
    a, b = OnnxPolicy(full)(x), OnnxPolicy(small)(x)
    err = np.abs(a - b)
    assert err.max() < 2e-2 * np.abs(a).max() and err.mean() < 5e-3 * np.abs(a).max()
    assert err.max() > 1e-4  # really quantised, not float32 under another name


def test_onnx_policy_folds_int8_weights_into_the_same_float32_graph(tmp_path):
    import onnxruntime as ort

    model, layout = _model("student")
    small = export_policy_onnx(model, tmp_path / "q.onnx", policy_metadata(layout, "transformer"), weights="int8")
    dequantized = convert_weight_storage(small, tmp_path / "dq.onnx", weights="float32")  # the int8 values, stored as float32
    x = np.random.default_rng(1).normal(size=(64, layout.size)).astype(np.float32)
    np.testing.assert_allclose(OnnxPolicy(small)(x), OnnxPolicy(dequantized)(x), atol=1e-5)  # no int8 arithmetic at run time
    ops = {}
    for name, path in (("int8", small), ("float32", dequantized)):
        options = policy_session_options(1)
        options.optimized_model_filepath = str(tmp_path / f"opt_{name}.onnx")
        ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        ops[name] = sorted(n.op_type for n in _graph(options.optimized_model_filepath).graph.node)
    assert "DequantizeLinear" not in ops["int8"] and "MatMulNBits" not in ops["int8"]
    assert ops["int8"] == ops["float32"]  # folded at load: the same kernels run


def test_quantize_per_channel_scales_each_output_channel_on_its_own():
    rng = np.random.default_rng(0)
    w = rng.normal(size=(64, 6)) * np.logspace(-3, 3, 6)  # columns (output channels of x @ w) 6 decades apart
    q, scale = quantize_per_channel(w, axis=1)
    assert q.dtype == np.int8 and scale.shape == (6,)
    err = np.abs(q * scale - w)
    assert np.all(err <= scale / 2 * (1 + 1e-6))
    assert np.all(err.max(axis=0) / np.abs(w).max(axis=0) <= 1 / 254 + 1e-6)  # the 1e-3 channel as exact as the 1e3 one
    rows, row_scale = quantize_per_channel(w.T, axis=0)
    np.testing.assert_array_equal(rows, q.T)
    np.testing.assert_allclose(row_scale, scale)
    zero, zero_scale = quantize_per_channel(np.zeros((3, 4)), axis=0)
    assert np.all(zero == 0) and np.all(zero_scale == 1.0)


def test_convert_weight_storage_reads_float16_and_int8_files(tmp_path):
    model, layout = _model("student")
    meta = policy_metadata(layout, "transformer", {"training": {"recipe": "r.yaml"}})
    half = export_policy_onnx(model, tmp_path / "h.onnx", meta, weights="float16")
    direct = export_policy_onnx(model, tmp_path / "q.onnx", meta, weights="int8")
    x = np.random.default_rng(2).normal(size=(64, layout.size)).astype(np.float32)
    back = convert_weight_storage(half, tmp_path / "f.onnx", weights="float32")  # float16 values read back exactly
    np.testing.assert_array_equal(OnnxPolicy(back)(x), OnnxPolicy(half)(x))
    assert back.stat().st_size > 1.9 * half.stat().st_size
    converted = convert_weight_storage(half, tmp_path / "c.onnx", weights="int8")
    assert abs(converted.stat().st_size - direct.stat().st_size) < 1000
    a = OnnxPolicy(direct)(x)
    assert np.abs(OnnxPolicy(converted)(x) - a).max() < 5e-3 * np.abs(a).max()  # only float16 rounding before quantising
    again = convert_weight_storage(converted, tmp_path / "c2.onnx", weights="int8")
    np.testing.assert_allclose(OnnxPolicy(again)(x), OnnxPolicy(converted)(x), atol=1e-6)  # re-quantising int8 is idempotent
    got, want = read_metadata(converted), read_metadata(half)
    assert got["weights"] == "int8" and {k: v for k, v in got.items() if k != "weights"} == {k: v for k, v in want.items() if k != "weights"}
    in_place = convert_weight_storage(back, weights="float16")
    assert in_place == back and read_metadata(back)["weights"] == "float16"
    with pytest.raises(ValueError, match="int4"):
        convert_weight_storage(half, tmp_path / "x.onnx", weights="int4")
    with pytest.raises(ValueError, match="float32"):
        export_policy_onnx(model, tmp_path / "y.onnx", meta, weights="fp16")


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
