"""The render worker process gives the same image as rendering in this process, and fails loudly."""

import os
import signal
from pathlib import Path

import numpy as np
import pytest

from omniclone.embodiment import DEFAULT_JOINT_POS
from omniclone.embodiment import head as H
from omniclone.rotations import yaw_to_quat
from omniclone.sim import G1Sim, G1SimConfig
from omniclone.sim.render_process import RenderProcess, RenderProcessError

HEIGHT, WIDTH = 120, 160


@pytest.fixture(scope="module")
def sim():
    s = G1Sim(G1SimConfig(decimation=1))
    s.reset()
    yield s
    s.close()


def test_worker_renders_the_same_image_as_this_process(sim):
    configured = []
    with RenderProcess(sim.model, H.HEAD_CAMERA_NAME, HEIGHT, WIDTH, configure=configured.append) as worker:
        assert configured == [worker.pid]
        images = []
        for yaw, head in ((0.0, (0.0, 0.0)), (0.8, (0.4, -0.3))):
            joints = DEFAULT_JOINT_POS + 0.2 * np.sin(np.arange(len(DEFAULT_JOINT_POS)) + yaw)
            sim.set_kinematic(np.array([0.1, -0.2, 0.78]), yaw_to_quat(yaw), joints, head=np.array(head))
            expected = sim.render(H.HEAD_CAMERA_NAME, HEIGHT, WIDTH)
            got = worker.render(sim.data.qpos.copy())
            assert got.shape == (HEIGHT, WIDTH, 3) and got.dtype == np.uint8
            np.testing.assert_array_equal(got, expected)
            assert worker.render_seconds > 0
            images.append(got)
        # the pose really reaches the worker: another pose, another picture
        assert np.abs(images[0].astype(int) - images[1]).mean() > 5


def test_bad_inputs_are_refused(sim):
    with pytest.raises(ValueError, match="no camera named 'nope'"):
        RenderProcess(sim.model, "nope", HEIGHT, WIDTH)
    with RenderProcess(sim.model, H.HEAD_CAMERA_NAME, HEIGHT, WIDTH) as worker:
        with pytest.raises(ValueError, match=rf"pose must have shape \({sim.model.nq},\)"):
            worker.render(np.zeros(sim.model.nq + 1))


def test_a_dead_worker_raises_and_close_cleans_up(sim):
    worker = RenderProcess(sim.model, H.HEAD_CAMERA_NAME, HEIGHT, WIDTH)
    folder = Path(worker._dir.name)
    assert folder.is_dir()
    os.kill(worker.pid, signal.SIGKILL)
    with pytest.raises(RenderProcessError, match=rf"worker {worker.pid} died \(exit code -9\)"):
        worker.render(sim.data.qpos.copy())
    worker.close()
    assert not folder.exists()


def test_closing_ends_the_worker(sim):
    worker = RenderProcess(sim.model, H.HEAD_CAMERA_NAME, HEIGHT, WIDTH)
    proc = worker._proc
    worker.render(sim.data.qpos.copy())
    worker.close()
    assert proc.returncode == 0


def test_movable_geoms_follow_the_parent_model_with_every_pose():
    import mujoco

    from omniclone.sim.render_process import scene_pose

    s = G1Sim(G1SimConfig(decimation=1))
    s.reset()
    m = s.model
    wrist = m.body("right_wrist_yaw_link").id
    hand = np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] == wrist and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH])
    with RenderProcess(s.model, H.TRACKING_CAMERA_NAME, HEIGHT, WIDTH, movable_geoms=hand) as worker:
        before = worker.render(scene_pose(s.model, s.data, hand))
        s.model.geom_pos[hand] += [0.0, -0.3, 0.3]  # the parent moves the hand's meshes up and out to the side
        s.set_kinematic(s.data.qpos[:3].copy(), s.data.qpos[3:7].copy(), DEFAULT_JOINT_POS)
        moved = worker.render(scene_pose(s.model, s.data, hand))
        here = s.render(H.TRACKING_CAMERA_NAME, HEIGHT, WIDTH).astype(int)
        assert np.abs(moved - here).max() <= 1 and np.abs(moved - here).mean() < 1e-3  # the chase camera: rounding at a few pixels
        assert (np.abs(moved.astype(int) - before).max(axis=-1) > 30).mean() > 0.003  # the small hand moved: ~0.6 % of the pixels change
        with pytest.raises(ValueError, match=f"{len(hand)} movable geoms"):
            worker.render(s.data.qpos.copy())
    s.close()
