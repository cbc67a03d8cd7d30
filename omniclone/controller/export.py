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
from omniclone.embodiment.g1 import ACTION_SCALE, DEFAULT_JOINT_POS, JOINT_NAMES, KD, KP
from omniclone.embodiment.timing import POLICY_HZ

METADATA_VERSION = 1
INPUT_NAME = "obs"
OUTPUT_NAME = "actions"


def policy_metadata(layout: ObservationLayout, architecture: str, extra: dict | None = None) -> dict[str, object]:
    """Everything a runtime needs to know about a policy besides its weights."""
    meta: dict[str, object] = {
        "omniclone_tracker_version": METADATA_VERSION,
        "kind": layout.kind,
        "architecture": architecture,
        "observation_tokens": [[name, size] for name, size in layout.tokens],
        "observation_size": layout.size,
        "future_offsets": list(layout.future_offsets),
        "key_bodies": list(KEY_BODIES),
        "joint_names": list(JOINT_NAMES),
        "joint_stiffness": KP.tolist(),
        "joint_damping": KD.tolist(),
        "default_joint_pos": DEFAULT_JOINT_POS.tolist(),
        "action_scale": ACTION_SCALE.tolist(),
        "policy_hz": POLICY_HZ,
    }
    meta.update(extra or {})
    return meta


def export_policy_onnx(model, path: str | Path, metadata: dict[str, object], fp16_weights: bool = False) -> Path:
    """Write an rsl_rl model (MLPModel or TransformerModel) as ONNX with metadata; returns the path.

    With `fp16_weights` the weights are stored in float16 and cast to float32 inside the graph
    (half the file size; onnxruntime folds the casts away when it loads the model).
    """
    import onnx
    import torch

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
        opset_version=18,
        input_names=[INPUT_NAME],
        output_names=[OUTPUT_NAME],
        dynamic_axes={INPUT_NAME: {0: "batch"}, OUTPUT_NAME: {0: "batch"}},
        dynamo=False,
    )
    proto = onnx.load(str(path))
    if fp16_weights:
        _store_weights_fp16(proto)
        metadata = {**metadata, "weights": "float16"}
    else:
        metadata = {**metadata, "weights": "float32"}
    del proto.metadata_props[:]
    for key, value in metadata.items():
        entry = proto.metadata_props.add()
        entry.key = key
        entry.value = json.dumps(value)
    onnx.save(proto, str(path))
    return path


def _store_weights_fp16(proto) -> None:
    """Replace each float32 initializer W by a float16 copy and a Cast back to float32 named W."""
    import onnx
    from onnx import helper, numpy_helper

    graph = proto.graph
    kept, casts = [], []
    for init in graph.initializer:
        if init.data_type == onnx.TensorProto.FLOAT and np.prod(init.dims) > 16:
            w = numpy_helper.to_array(init).astype(np.float16)
            half = numpy_helper.from_array(w, name=init.name + "__fp16")
            kept.append(half)
            casts.append(helper.make_node("Cast", [half.name], [init.name], to=onnx.TensorProto.FLOAT, name=init.name + "__cast"))
        else:
            kept.append(init)
    del graph.initializer[:]
    graph.initializer.extend(kept)
    nodes = list(graph.node)
    del graph.node[:]
    graph.node.extend(casts + nodes)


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
