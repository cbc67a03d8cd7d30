"""Where the G1 robot description lives: mjlab's own G1 asset, shared by training and runtime."""

from __future__ import annotations

import importlib.util
from functools import lru_cache
from pathlib import Path


class AssetNotFoundError(FileNotFoundError):
    """The mjlab G1 asset could not be located."""


@lru_cache(maxsize=1)
def g1_mjcf_path() -> Path:
    """Path of mjlab's G1 29-DoF MJCF (found without importing mjlab, which pulls in torch and warp)."""
    spec = importlib.util.find_spec("mjlab")
    if spec is None or not spec.submodule_search_locations:
        raise AssetNotFoundError(
            "mjlab is not installed: the G1 model is taken from mjlab's asset zoo "
            "(mjlab/asset_zoo/robots/unitree_g1/xmls/g1.xml). Install the project with its lock file."
        )
    root = Path(next(iter(spec.submodule_search_locations)))
    path = root / "asset_zoo" / "robots" / "unitree_g1" / "xmls" / "g1.xml"
    if not path.is_file():
        raise AssetNotFoundError(f"mjlab is installed at {root} but {path} is missing")
    return path
