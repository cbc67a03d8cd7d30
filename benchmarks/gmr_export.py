"""GMR (YanjieZe/GMR, MIT), the issue's anchor retargeter, on LAFAN1 BVH files: one `<clip>.npz` per file for
`retarget_quality.py` (OMNICLONE_GMR_OUTPUT names the folder). Not an OmniClone dependency: run it with the
interpreter of an environment GMR is installed in (mink, mujoco, qpsolvers), pointing at a GMR checkout:

    /path/to/gmr_venv/bin/python benchmarks/gmr_export.py --gmr /path/to/GMR OUT_DIR clip.bvh [...]

Each npz holds `qpos` (T, 36: root position, root quaternion w x y z, the G1's 29 joints in SDK order, as GMR's
G1 model orders them) at the BVH's frame rate, `fps`, and `frame_seconds` (wall time of each `retarget` call).
"""

import argparse
import sys
import time
import types
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gmr", type=Path, required=True, help="GMR checkout (holds general_motion_retargeting/ and assets/)")
    parser.add_argument("out", type=Path)
    parser.add_argument("files", type=Path, nargs="+")
    args = parser.parse_args()
    package = args.gmr / "general_motion_retargeting"
    if not (package / "motion_retarget.py").is_file():
        sys.exit(f"--gmr {args.gmr}: no general_motion_retargeting/motion_retarget.py (expected a GMR checkout)")
    # the package's __init__ also imports its viewer and a torch kinematics model that retargeting does not use
    stub = types.ModuleType("general_motion_retargeting")
    stub.__path__ = [str(package)]
    sys.modules["general_motion_retargeting"] = stub
    from general_motion_retargeting.motion_retarget import GeneralMotionRetargeting
    from general_motion_retargeting.utils.lafan1 import load_lafan1_file

    args.out.mkdir(parents=True, exist_ok=True)
    for path in args.files:
        frames, height = load_lafan1_file(str(path))
        fps = 1.0 / float(next(ln for ln in path.read_text().splitlines() if ln.startswith("Frame Time:")).split(":")[1])
        gmr = GeneralMotionRetargeting(src_human="bvh", tgt_robot="unitree_g1", actual_human_height=height)
        qpos, seconds = [], []
        for frame in frames:
            t = time.perf_counter()
            qpos.append(np.asarray(gmr.retarget(frame), dtype=np.float64).copy())
            seconds.append(time.perf_counter() - t)
        out = args.out / f"{path.stem}.npz"
        np.savez(out, qpos=np.array(qpos), fps=round(fps, 3), frame_seconds=np.array(seconds))
        print(f"{out}: {len(qpos)} frames, {len(qpos) / sum(seconds):.1f} frames/s")


if __name__ == "__main__":
    main()
