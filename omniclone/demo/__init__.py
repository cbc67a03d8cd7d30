"""The main job, `omniclone demo`: the whole of OmniClone on the simulated G1 in one run.

Stages (each in `stages.py`, driven by `pipeline.py`, written up by `report.py`):
retarget a human BVH to the G1 -> record scripted pick_place episodes through UDP teleop into the
`omniclone_g1` sim robot -> post-train ACT on them and score it with `omniclone task eval` -> a mini
OmniBench of the default tracker and the hold baseline -> a one-page report with the task's SR table,
renders, plots and figures.
Builds on every other package, like `cli`.
"""

from omniclone.demo.config import STAGES, DemoConfig, DemoInputError

__all__ = ["STAGES", "DemoConfig", "DemoInputError"]
