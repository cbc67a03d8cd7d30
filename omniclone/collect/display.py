"""`RecordView`: what `lerobot-record --display_data=true` shows of `omniclone_g1` in rerun, beyond LeRobot's own logging.

LeRobot logs every observation and action key as its own scalar entity (`observation.<key>`,
`action.<key>`, the head image as `observation.head`) and lays them out as one "observation" and one
"action" plot of 47 lines each. This view, driven by the robot's `get_observation`, adds:
- `tracking_error`: per joint group (`layout.GROUPS`), the state's RMS distance from the command
  tracked at that tick (rad; hands in closure fraction; the waist orientation as an angle, rad);
- names and widths for LeRobot's series (`<joint> state` thick, `<joint> command` thin, one colour
  per joint), logged once as static properties of LeRobot's own entities;
- a layout (sent once, after LeRobot's): the head camera and the tracking error, then one plot per
  joint group holding that group's state and command lines together.
It logs only while rerun's global recording exists (LeRobot's `init_rerun`), so it costs nothing otherwise.
"""

from __future__ import annotations

import sys

import numpy as np

from omniclone import rotations as rot
from omniclone.collect.layout import ACTION_NAMES, CAMERA_KEY, GROUPS, QUATERNION_GROUPS, STATE_NAMES

OBS_PREFIX, ACTION_PREFIX = "observation.", "action."  # LeRobot's entity prefixes (lerobot.utils.constants)
TRACKING_ERROR_ENTITY: str = "tracking_error"
# One colour per joint of a group (at most 7), the same for its state and command lines.
PALETTE: tuple[tuple[int, int, int], ...] = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40),
                                              (148, 103, 189), (140, 86, 75), (227, 119, 194))
STATE_WIDTH, COMMAND_WIDTH = 2.5, 1.0


def _short(key: str) -> str:
    return key.removesuffix(".pos").removesuffix("_joint")


def tracking_error(state: np.ndarray, command: np.ndarray) -> np.ndarray:
    """Per group of `GROUPS`, in its order: RMS of state - command, or the rotation angle between the quaternions."""
    out = np.empty(len(GROUPS))
    for i, (name, (a, b)) in enumerate(GROUPS.items()):
        if name in QUATERNION_GROUPS:
            out[i] = float(rot.quat_error_angle(state[a:b], command[a:b]))
        else:
            out[i] = float(np.sqrt(np.mean((state[a:b] - command[a:b]) ** 2)))
    return out


def group_entities(group: str) -> tuple[list[str], list[str]]:
    """LeRobot's entity paths of one group: its observation (state) series and its action (command) series."""
    a, b = GROUPS[group]
    return [OBS_PREFIX + k for k in STATE_NAMES[a:b]], [ACTION_PREFIX + k for k in ACTION_NAMES[a:b]]


def blueprint(with_camera: bool):
    """Head camera and tracking error on the left; one plot per joint group (state and command together) on the right;
    side panels collapsed (the viewer's buttons at the top right bring them back)."""
    import rerun.blueprint as rrb

    left = [rrb.TimeSeriesView(origin=TRACKING_ERROR_ENTITY, name="tracking error per group")]
    if with_camera:
        left.insert(0, rrb.Spatial2DView(origin=OBS_PREFIX + CAMERA_KEY, name="head camera"))
    groups = [rrb.TimeSeriesView(name=f"{g}: state vs command", contents=sum(group_entities(g), [])) for g in GROUPS]
    return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(*left), rrb.Grid(*groups), column_shares=[2, 3]), collapse_panels=True)


class RecordView:
    """Called by `OmniCloneG1.get_observation` each tick; logs to rerun only when LeRobot has started it."""

    def __init__(self, with_camera: bool) -> None:
        self.with_camera = with_camera
        self._styled = False
        self._laid_out = False
        self.logged = 0

    @staticmethod
    def _rerun():
        """rerun, when LeRobot (or anyone) has initialised its global recording; else None."""
        rr = sys.modules.get("rerun")  # never imported here: LeRobot imports it for --display_data=true
        if rr is None or rr.get_global_data_recording() is None:
            return None
        return rr

    def log_tick(self, state: np.ndarray, command: np.ndarray, after_first_action: bool) -> None:
        """Log the tick's tracking error (state and command: 47-vectors in `STATE_NAMES` order).

        `after_first_action`: LeRobot has logged at least one step, so its layout is out and this one can replace it."""
        rr = self._rerun()
        if rr is None:
            return
        if not self._styled:
            self._style(rr)
        rr.log(TRACKING_ERROR_ENTITY, rr.Scalars(tracking_error(state, command)))
        self.logged += 1
        if after_first_action and not self._laid_out:
            rr.send_blueprint(blueprint(self.with_camera))
            self._laid_out = True

    def _style(self, rr) -> None:
        names = [f"{g} ({'rad' if 'hand' not in g else 'closure'})" for g in GROUPS]
        rr.log(TRACKING_ERROR_ENTITY, rr.SeriesLines(names=names), static=True)
        for group in GROUPS:
            for j, (obs, act) in enumerate(zip(*group_entities(group), strict=True)):
                color = PALETTE[j % len(PALETTE)]
                joint = _short(obs.removeprefix(OBS_PREFIX))
                rr.log(obs, rr.SeriesLines(names=f"{joint} state", colors=color, widths=STATE_WIDTH), static=True)
                rr.log(act, rr.SeriesLines(names=f"{joint} command", colors=color, widths=COMMAND_WIDTH), static=True)
        self._styled = True
