"""ONNX Runtime sessions for external policies: one CPU thread each, so episodes can run in parallel processes."""

from __future__ import annotations

import json
from pathlib import Path

from omniclone.bench.errors import PolicySpecError


def cpu_session(path: str | Path):
    """An onnxruntime InferenceSession on one CPU thread; a clear error for a missing or unreadable file."""
    import onnxruntime as ort

    path = Path(path)
    if not path.is_file():
        raise PolicySpecError(f"{path}: no such ONNX file")
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    options.log_severity_level = 3
    try:
        return ort.InferenceSession(str(path), sess_options=options, providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own exception types for corrupt graphs
        raise PolicySpecError(f"{path}: not a loadable ONNX graph ({exc})") from exc


def onnx_metadata(session) -> dict[str, object]:
    """The graph's metadata_props, values JSON-decoded where they are JSON."""
    raw = session.get_modelmeta().custom_metadata_map
    out: dict[str, object] = {}
    for key, value in raw.items():
        try:
            out[key] = json.loads(value)
        except (TypeError, ValueError):
            out[key] = value
    return out


def require_io(session, path: str | Path, inputs: dict[str, int], outputs: tuple[str, ...]) -> None:
    """Check input names and trailing widths and output names against an adapter's expectations."""
    have_in = {i.name: i.shape for i in session.get_inputs()}
    for name, width in inputs.items():
        if name not in have_in:
            raise PolicySpecError(f"{path}: ONNX input {name!r} missing (inputs: {sorted(have_in)})")
        last = have_in[name][-1]
        if isinstance(last, int) and last != width:
            raise PolicySpecError(f"{path}: ONNX input {name!r} has width {last}, expected {width}")
    have_out = {o.name for o in session.get_outputs()}
    missing = [o for o in outputs if o not in have_out]
    if missing:
        raise PolicySpecError(f"{path}: ONNX outputs {missing} missing (outputs: {sorted(have_out)})")
