"""A real human BVH for the demo's tests: assimp-testmodels' CMU clip, or ../shared/data/bvh (skipped when neither is here)."""

from __future__ import annotations

from pathlib import Path

import pytest

from omniclone.demo.config import ASSIMP_BVH_DIR, DEFAULT_BVH_NAME
from tests.conftest import SHARED_DATA


@pytest.fixture(scope="session")
def cmu_bvh() -> Path:
    for path in (ASSIMP_BVH_DIR / DEFAULT_BVH_NAME, SHARED_DATA / "bvh" / DEFAULT_BVH_NAME):
        if path.is_file():
            return path
    pytest.skip(f"no {DEFAULT_BVH_NAME}: install assimp-testmodels (apt) or provide ../shared/data/bvh")


@pytest.fixture(scope="session")
def retargeted(cmu_bvh, tmp_path_factory) -> dict:
    from omniclone.demo.stages import retarget_stage

    return retarget_stage(cmu_bvh, tmp_path_factory.mktemp("demo_retarget"))
