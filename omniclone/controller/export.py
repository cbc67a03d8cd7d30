"""ONNX export of a trained tracker policy with the metadata a deployment needs to run it.

The graph takes the flat observation `obs` (1, D) float32 and returns the raw `actions` (1, 29);
observation normalisation is inside the graph. The metadata (ONNX `metadata_props`, values
JSON-encoded) records the robot facts and the observation contract: joint names, PD gains,
default pose, action scale, observation layout (token names and sizes), future-frame offsets,
key bodies and the policy rate, so `OnnxPolicy` can check a file against the running robot.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from omniclone.controller.observations import KEY_BODIES, ObservationLayout
from omniclone.embodiment.actuation import MJLAB_ACTUATION, ActuationModel
from omniclone.embodiment.g1 import JOINT_NAMES
from omniclone.embodiment.timing import POLICY_HZ

METADATA_VERSION = 2  # 2: the actuation model (gains, default pose, action scale, torque limits, dt, damping)
INPUT_NAME = "obs"
OUTPUT_NAME = "actions"


def policy_metadata(layout: ObservationLayout, architecture: str, extra: dict | None = None, actuation: ActuationModel = MJLAB_ACTUATION) -> dict[str, object]:
    """Everything a runtime needs to know about a policy besides its weights, its actuation model included."""
    meta: dict[str, object] = {
        "omniclone_tracker_version": METADATA_VERSION,
        "kind": layout.kind,
        "architecture": architecture,
        "observation_tokens": [[name, size] for name, size in layout.tokens],
        "observation_size": layout.size,
        "future_offsets": list(layout.future_offsets),
        "key_bodies": list(KEY_BODIES),
        "joint_names": list(JOINT_NAMES),
        "joint_stiffness": actuation.kp.tolist(),
        "joint_damping": actuation.kd.tolist(),
        "default_joint_pos": actuation.default_joint_pos.tolist(),
        "action_scale": actuation.action_scale.tolist(),
        "actuation": actuation.to_metadata(),
        "policy_hz": POLICY_HZ,
    }
    meta.update(extra or {})
    return meta


WEIGHT_STORAGES = ("float32", "float16", "int8")
OPSET = 18  # per-axis DequantizeLinear (opset >= 13) is valid here; its scale must be float32 before opset 19
INT8_MIN_ELEMENTS = 4096  # smaller weight matrices stay float16: per-channel scales would eat most of the saving
FLOAT16_MIN_ELEMENTS = 17  # scalars and tiny vectors stay float32
_FP16_SUFFIX = "__fp16"
_INT8_SUFFIX = "__int8"
_SCALE_SUFFIX = "__scale"


def export_policy_onnx(model, path: str | Path, metadata: dict[str, object], weights: str = "float32") -> Path:
    """Write an rsl_rl model (MLPModel or TransformerModel) as ONNX with metadata; returns the path.

    `weights` picks how the weights are stored in the file: float32, float16 (half the size) or int8
    (a quarter; see `_store_weights`). The graph always computes in float32: the weights pass through
    Cast/DequantizeLinear nodes that `OnnxPolicy` constant-folds when it loads the file.
    """
    import onnx
    import torch

    _check_storage(weights)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    wrapper = model.as_onnx(verbose=False)
    wrapper.to("cpu")
    wrapper.eval()
    dummy = torch.zeros(1, int(metadata["observation_size"]))
    torch.onnx.export(
        wrapper,
        (dummy,),
        str(path),
        export_params=True,
        opset_version=OPSET,
        input_names=[INPUT_NAME],
        output_names=[OUTPUT_NAME],
        dynamic_axes={INPUT_NAME: {0: "batch"}, OUTPUT_NAME: {0: "batch"}},
        dynamo=False,
    )
    proto = onnx.load(str(path))
    _store_weights(proto, weights)
    _write_metadata(proto, {**metadata, "weights": weights})
    onnx.save(proto, str(path))
    return path


def convert_weight_storage(src: str | Path, dst: str | Path | None = None, weights: str = "int8") -> Path:
    """Re-store the weights of an exported policy (float32, float16 or int8 file) as `weights`; returns `dst`.

    For shipping a smaller file when only the ONNX is left (no checkpoint): the weights are read back as
    the float32 values the graph computes with, then stored anew; `dst=None` rewrites `src` in place.
    """
    import onnx

    _check_storage(weights)
    src = Path(src)
    dst = src if dst is None else Path(dst)
    proto = onnx.load(str(src))
    _weights_as_float32(proto)
    _store_weights(proto, weights)
    _set_metadata(proto, "weights", weights)
    onnx.checker.check_model(proto)
    dst.parent.mkdir(parents=True, exist_ok=True)
    onnx.save(proto, str(dst))
    return dst


def _store_weights(proto, weights: str) -> None:
    """Store the float32 initializers of `proto` (a float32 graph) as `weights`, each behind a node giving back its name.

    float16: every float tensor above 16 values becomes float16 + Cast. int8: each large weight matrix
    of a MatMul/Gemm becomes int8 with one symmetric scale per output channel + DequantizeLinear along
    that axis (a quarter of the float32 size); biases, norms, normaliser statistics and other small or
    non-matrix tensors become float16 as above.
    """
    _check_storage(weights)
    if weights == "float32":
        return
    axes = _output_channel_axes(proto.graph) if weights == "int8" else {}
    _replace_initializers(proto.graph, lambda init: _stored(init, axes.get(init.name)))


def _weights_as_float32(proto) -> None:
    """Fold the weight-storage nodes of `proto` (Cast of a float16, DequantizeLinear of an int8 initializer) into float32 initializers."""
    import onnx
    from onnx import numpy_helper

    graph = proto.graph
    inits = {init.name: init for init in graph.initializer}
    folded, nodes = [], []
    for node in graph.node:
        if node.input and all(name in inits for name in node.input if name):
            args = [numpy_helper.to_array(inits[name]) for name in node.input if name]
            if node.op_type == "Cast" and args[0].dtype == np.float16 and _attr(node, "to") == onnx.TensorProto.FLOAT:
                folded.append(numpy_helper.from_array(args[0].astype(np.float32), name=node.output[0]))
                continue
            if node.op_type == "DequantizeLinear":
                folded.append(numpy_helper.from_array(_dequantize(*args, axis=_attr(node, "axis", 1)), name=node.output[0]))
                continue
        nodes.append(node)
    used = {name for node in nodes for name in node.input} | {out.name for out in graph.output}
    kept = [init for init in graph.initializer if init.name in used]
    del graph.initializer[:]
    graph.initializer.extend(kept + folded)
    del graph.node[:]
    graph.node.extend(nodes)


def quantize_per_channel(w: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric int8 quantisation of `w` with one float32 scale per index of `axis` (zero point 0): (q, scale)."""
    w = np.asarray(w, dtype=np.float32)
    reduce = tuple(i for i in range(w.ndim) if i != axis % w.ndim)
    amax = np.abs(w).max(axis=reduce)
    scale = np.where(amax > 0, amax / 127.0, 1.0).astype(np.float32)
    shape = [1] * w.ndim
    shape[axis] = -1
    q = np.clip(np.rint(w / scale.reshape(shape)), -127, 127).astype(np.int8)
    return q, scale


def _dequantize(q: np.ndarray, scale: np.ndarray, zero_point: np.ndarray | None = None, axis: int = 1) -> np.ndarray:
    """What DequantizeLinear computes (per-tensor or per-axis), in numpy."""
    shape = [1] * q.ndim
    if np.ndim(scale) == 1:
        shape[axis] = -1
    zp = 0 if zero_point is None else zero_point.astype(np.float32).reshape(shape)
    return ((q.astype(np.float32) - zp) * scale.astype(np.float32).reshape(shape)).astype(np.float32)


def _output_channel_axes(graph) -> dict[str, int]:
    """Initializer name -> its output-channel axis, for 2-D weights used only as MatMul/Gemm B inputs and large enough for int8."""
    import onnx

    inits = {init.name: init for init in graph.initializer}
    axes: dict[str, set[int | None]] = {}
    for node in graph.node:
        for i, name in enumerate(node.input):
            if name not in inits:
                continue
            if node.op_type == "MatMul" and i == 1:
                axis = 1  # x (.., K) @ W (K, N)
            elif node.op_type == "Gemm" and i == 1:
                axis = 0 if _attr(node, "transB", 0) else 1  # transB: W is (N, K)
            else:
                axis = None
            axes.setdefault(name, set()).add(axis)
    out = {}
    for name, seen in axes.items():
        init = inits[name]
        if len(seen) == 1 and None not in seen and len(init.dims) == 2 and init.data_type == onnx.TensorProto.FLOAT \
                and int(np.prod(init.dims)) >= INT8_MIN_ELEMENTS:
            out[name] = seen.pop()
    return out


def _stored(init, int8_axis: int | None):
    """New initializers and the node giving back float32 `init.name`, or None to keep `init` as it is."""
    import onnx
    from onnx import helper, numpy_helper

    if init.data_type != onnx.TensorProto.FLOAT:
        return None
    w = numpy_helper.to_array(init)
    if int8_axis is not None:
        q, scale = quantize_per_channel(w, int8_axis)
        stored = [numpy_helper.from_array(q, name=init.name + _INT8_SUFFIX), numpy_helper.from_array(scale, name=init.name + _SCALE_SUFFIX)]
        node = helper.make_node("DequantizeLinear", [s.name for s in stored], [init.name], axis=int8_axis, name=init.name + "__dequantize")
        return stored, node
    if w.size >= FLOAT16_MIN_ELEMENTS:
        half = numpy_helper.from_array(w.astype(np.float16), name=init.name + _FP16_SUFFIX)
        return [half], helper.make_node("Cast", [half.name], [init.name], to=onnx.TensorProto.FLOAT, name=init.name + "__cast")
    return None


def _replace_initializers(graph, stored) -> None:
    """Swap each initializer for what `stored(init)` gives (initializers + one node in front of the graph)."""
    kept, front = [], []
    for init in graph.initializer:
        result = stored(init)
        if result is None:
            kept.append(init)
        else:
            kept.extend(result[0])
            front.append(result[1])
    del graph.initializer[:]
    graph.initializer.extend(kept)
    nodes = list(graph.node)
    del graph.node[:]
    graph.node.extend(front + nodes)


def _write_metadata(proto, metadata: dict[str, object]) -> None:
    """Replace the ONNX metadata_props by `metadata`, values JSON-encoded."""
    del proto.metadata_props[:]
    for key, value in metadata.items():
        proto.metadata_props.add(key=key, value=json.dumps(value))


def _set_metadata(proto, key: str, value: object) -> None:
    """Set one metadata entry (JSON-encoded), leaving the others as they are."""
    for entry in proto.metadata_props:
        if entry.key == key:
            entry.value = json.dumps(value)
            return
    proto.metadata_props.add(key=key, value=json.dumps(value))


def _attr(node, name: str, default=None):
    """The value of attribute `name` of an ONNX node, or `default`."""
    from onnx import helper

    for attr in node.attribute:
        if attr.name == name:
            return helper.get_attribute_value(attr)
    return default


def _check_storage(weights: str) -> None:
    """Refuse a storage name that is not one of WEIGHT_STORAGES, naming the choices."""
    if weights not in WEIGHT_STORAGES:
        raise ValueError(f"weights={weights!r}: expected one of {WEIGHT_STORAGES}")


def read_metadata(path: str | Path) -> dict[str, object]:
    """The metadata of an exported policy (values decoded from JSON)."""
    import onnx

    proto = onnx.load(str(path), load_external_data=False)
    out: dict[str, object] = {}
    for entry in proto.metadata_props:
        try:
            out[entry.key] = json.loads(entry.value)
        except json.JSONDecodeError:
            out[entry.key] = entry.value
    return out
