"""Offscreen rendering speed of the head camera (480x640) on this CPU, with and without our render settings.

Why: the D455 head camera runs at 30 Hz; software GL must render it in well under 33 ms to leave the
core for control. Our scene disables shadows, multisampling and reflections and decimates the visual
meshes (visual only: they carry no mass and no contacts).
"""

import os
import time

import omniclone  # noqa: F401  (selects the offscreen GL backend before mujoco is imported)

import mujoco  # noqa: E402

from _report import write_section  # noqa: E402
from omniclone.embodiment import head as H  # noqa: E402
from omniclone.embodiment.scene import SceneOptions, build_g1_spec  # noqa: E402
from omniclone.sim import G1Sim  # noqa: E402


def fps(model: mujoco.MjModel, camera: str, frames: int = 30) -> float:
    sim = G1Sim(model=model)
    sim.render(camera)
    t = time.perf_counter()
    for _ in range(frames):
        sim.render(camera)
    sim.close()
    return frames / (time.perf_counter() - t)


def variant(full_meshes: bool, shadows: bool) -> mujoco.MjModel:
    spec = build_g1_spec(SceneOptions(visual_mesh_fraction=None if full_meshes else SceneOptions().visual_mesh_fraction))
    if shadows:
        spec.visual.quality.shadowsize = 4096
        spec.visual.quality.offsamples = 4
    return spec.compile()


def main() -> None:
    rows = []
    for label, full, shadows in (
        ("MuJoCo defaults (full meshes, shadows, 4x MSAA)", True, True),
        ("full meshes, no shadows/MSAA", True, False),
        ("OmniClone scene (decimated visual meshes, no shadows/MSAA)", False, False),
    ):
        model = variant(full, shadows)
        head = fps(model, H.HEAD_CAMERA_NAME)
        track = fps(model, H.TRACKING_CAMERA_NAME)
        rows.append((label, head, track))
        print(f"{label}: head camera {head:.1f} frames/s, tracking camera {track:.1f} frames/s")
    ours = rows[-1][1]
    body = "\n".join(
        [
            f"Backend: {os.environ.get('MUJOCO_GL')}, 480x640 RGB, one core.",
            "",
            "| render settings | head camera frames/s | tracking camera frames/s |",
            "|---|---:|---:|",
            *[f"| {label} | {h:.1f} | {t:.1f} |" for label, h, t in rows],
            "",
            f"A 30 Hz head camera costs {100 * 30 / ours:.0f} % of one core with the OmniClone settings "
            f"({1000 / ours:.1f} ms per frame).",
        ]
    )
    write_section("render_speed", "Head camera rendering on the CPU (foundation)", body)


if __name__ == "__main__":
    main()
