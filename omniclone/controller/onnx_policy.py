"""`OnnxPolicy`: an exported tracker policy run by onnxruntime on the CPU, checked against the robot it drives."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from omniclone.controller.observations import KEY_BODIES, ObservationLayout
from omniclone.embodiment.actuation import MJLAB_ACTUATION, ActuationModel
from omniclone.embodiment.g1 import JOINT_NAMES, NUM_JOINTS
from omniclone.embodiment.timing import POLICY_HZ


class PolicyMetadataError(ValueError):
    """An ONNX file whose metadata does not match the robot or the observation builders."""


class OnnxPolicy:
    """Observation (D,) or (B, D) float32 -> raw actions (29,) or (B, 29), with the file's observation layout."""

    def __init__(self, path: str | Path, threads: int = 1) -> None:
        import onnxruntime as ort

        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"no ONNX policy at {self.path}")
        self.session = ort.InferenceSession(str(self.path), policy_session_options(threads), providers=["CPUExecutionProvider"])
        raw = self.session.get_modelmeta().custom_metadata_map
        try:
            self.metadata = {k: json.loads(v) for k, v in raw.items()}
        except json.JSONDecodeError as exc:
            raise PolicyMetadataError(f"{self.path}: metadata is not OmniClone's JSON ({exc})") from exc
        self.layout = self._check(self.metadata)
        self.actuation = self._actuation(self.metadata)
        self.input_name = self.session.get_inputs()[0].name
        self.output_name = self.session.get_outputs()[0].name

    def _check(self, meta: dict) -> ObservationLayout:
        missing = [k for k in ("kind", "observation_tokens", "future_offsets", "joint_names", "action_scale", "policy_hz") if k not in meta]
        if missing:
            raise PolicyMetadataError(f"{self.path}: metadata lacks {missing} (not an OmniClone tracker export)")
        if tuple(meta["joint_names"]) != JOINT_NAMES:
            raise PolicyMetadataError(f"{self.path}: joint_names differ from omniclone.embodiment.JOINT_NAMES")
        if tuple(meta.get("key_bodies", KEY_BODIES)) != KEY_BODIES:
            raise PolicyMetadataError(f"{self.path}: key_bodies {meta['key_bodies']} differ from {KEY_BODIES}")
        if abs(float(meta["policy_hz"]) - POLICY_HZ) > 1e-9:
            raise PolicyMetadataError(f"{self.path}: policy_hz {meta['policy_hz']}, expected {POLICY_HZ}")
        layout = ObservationLayout(str(meta["kind"]), tuple(int(k) for k in meta["future_offsets"]), tuple((str(n), int(s)) for n, s in meta["observation_tokens"]))
        if "observation_size" in meta and int(meta["observation_size"]) != layout.size:
            raise PolicyMetadataError(f"{self.path}: observation_size {meta['observation_size']} != sum of tokens {layout.size}")
        return layout

    def _actuation(self, meta: dict) -> ActuationModel:
        """The file's actuation model; files from before metadata version 2 ran in mjlab's (and must say so)."""
        if "actuation" not in meta:
            legacy = ("action_scale", MJLAB_ACTUATION.action_scale), ("default_joint_pos", MJLAB_ACTUATION.default_joint_pos)
            for key, expected in legacy:
                if key in meta and not np.allclose(meta[key], expected, rtol=1e-6, atol=1e-9):
                    raise PolicyMetadataError(f"{self.path}: {key} differs from mjlab's and the file has no actuation model")
            return MJLAB_ACTUATION
        try:
            return ActuationModel.from_metadata(meta["actuation"], source=f"{self.path}: metadata")
        except ValueError as exc:
            raise PolicyMetadataError(str(exc)) from exc

    @property
    def kind(self) -> str:
        return self.layout.kind

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        single = x.ndim == 1
        if single:
            x = x[None]
        if x.shape[-1] != self.layout.size:
            raise ValueError(f"observation has {x.shape[-1]} values, the policy {self.path.name} takes {self.layout.size}")
        out = self.session.run([self.output_name], {self.input_name: x})[0]
        if out.shape[-1] != NUM_JOINTS:
            raise PolicyMetadataError(f"{self.path}: policy returns {out.shape[-1]} actions, expected {NUM_JOINTS}")
        return out[0] if single else out


def policy_session_options(threads: int = 1):
    """onnxruntime session options for a batch-1 policy: `threads` intra-op threads, sequential, weights folded at load.

    OmniClone's exports use DequantizeLinear only to store int8 weights. By default onnxruntime keeps
    those nodes (to fuse them into quantized kernels, e.g. MatMulNBits, which also quantize the
    activations) and runs the rest every call; `session.disable_quant_qdq` makes it constant-fold
    them at load, so an int8 file runs the same float32 graph as its float32 export.
    """
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.add_session_config_entry("session.disable_quant_qdq", "1")
    return options
