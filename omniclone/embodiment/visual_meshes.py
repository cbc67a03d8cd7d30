"""Lighter visual meshes for offscreen rendering on a CPU.

The G1's STL meshes hold ~390k triangles, which software GL spends most of a frame on.
Visual geoms have no mass and no contacts, so decimating them changes how the robot looks,
never how it moves. Results are cached on disk, keyed by mesh file content and ratio.
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path

import numpy as np

DEFAULT_KEEP_FRACTION = 0.12  # ~47k triangles for the whole robot; silhouettes stay smooth at 640x480
MIN_FACES = 300


def _cache_root() -> Path:
    from omniclone.motion.sources import cache_dir  # late import: motion sits beside embodiment

    return cache_dir() / "meshes"


@lru_cache(maxsize=None)
def decimated_mesh(path: Path, keep_fraction: float = DEFAULT_KEEP_FRACTION) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3) float64, faces (m, 3) int32) of an STL reduced to `keep_fraction` of its faces."""
    data = Path(path).read_bytes()
    key = hashlib.sha256(data + f"{keep_fraction:.4f}".encode()).hexdigest()[:20]
    cached = _cache_root() / f"{Path(path).stem}-{key}.npz"
    if cached.is_file():
        with np.load(cached) as npz:
            return npz["vertices"], npz["faces"]
    import fast_simplification
    import trimesh

    mesh = trimesh.load(Path(path), force="mesh")
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int32)
    if len(faces) > MIN_FACES:
        reduction = max(0.0, 1.0 - max(keep_fraction, MIN_FACES / len(faces)))
        v, f = fast_simplification.simplify(vertices.astype(np.float32), faces, target_reduction=reduction)
        vertices, faces = np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int32)
    cached.parent.mkdir(parents=True, exist_ok=True)
    tmp = cached.with_suffix(f".{os.getpid()}.tmp.npz")  # one per process: concurrent writers never share it
    np.savez(tmp, vertices=vertices, faces=faces)
    tmp.replace(cached)
    return vertices, faces
