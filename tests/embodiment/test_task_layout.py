"""Task layouts: seeded, on their furniture, object and target apart."""

import numpy as np
import pytest

from omniclone.embodiment.task_layout import MIN_OBJECT_TARGET_DISTANCE, TASK_NAMES, check_scene_name, sample_layout


def _inside(slab, xy, margin):
    (cx, cy, _), (hx, hy) = slab.top_centre, slab.half_size
    return abs(xy[0] - cx) <= hx - margin and abs(xy[1] - cy) <= hy - margin


@pytest.mark.parametrize("task", TASK_NAMES)
def test_layouts_are_seeded_and_physically_consistent(task):
    assert sample_layout(task, 7) == sample_layout(task, 7)
    layouts = [sample_layout(task, s) for s in range(50)]
    assert len({lay.object_pos for lay in layouts}) == 50
    for lay in layouts:
        support = lay.shelf if task == "squat_pick_place" else lay.table
        assert lay.object_pos[2] == pytest.approx(support.top_centre[2] + lay.object_edge / 2)
        assert _inside(support, lay.object_pos, lay.object_edge / 2)
        assert _inside(lay.table, lay.target_centre, lay.target_half_size)
        assert lay.target_centre[2] == lay.table.top_centre[2]
        d = np.hypot(lay.target_centre[0] - lay.object_pos[0], lay.target_centre[1] - lay.object_pos[1])
        assert d >= MIN_OBJECT_TARGET_DISTANCE
    if task == "squat_pick_place":
        assert all(lay.support_top_z <= lay.table.top_centre[2] - 0.3 for lay in layouts)


def test_bad_names_say_what_is_expected():
    with pytest.raises(ValueError, match="pick_place, squat_pick_place"):
        sample_layout("stack", 0)
    with pytest.raises(ValueError, match="robot.scene must be one of empty, pick_place"):
        check_scene_name("kitchen", "robot.scene")
