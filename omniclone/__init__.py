"""OmniClone: whole-body teleoperation, demonstration collection and VLA post-training for the Unitree G1."""

import os as _os


def _choose_offscreen_gl() -> None:
    """Pick MuJoCo's offscreen GL backend before mujoco is imported: EGL with a GPU, OSMesa on a bare CPU."""
    if "MUJOCO_GL" in _os.environ or _os.environ.get("DISPLAY"):
        return
    has_gpu = _os.path.exists("/dev/nvidia0") or any(
        name.startswith("renderD") for name in (_os.listdir("/dev/dri") if _os.path.isdir("/dev/dri") else [])
    )
    backend = "egl" if has_gpu else "osmesa"
    _os.environ["MUJOCO_GL"] = backend
    _os.environ.setdefault("PYOPENGL_PLATFORM", backend)


_choose_offscreen_gl()

__version__ = "0.1.0"
