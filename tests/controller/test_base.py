import numpy as np
import pytest

from omniclone.controller import Controller, HoldController, JointReplayController, TrackerAction
from omniclone.embodiment import DEFAULT_JOINT_POS
from omniclone.sim import G1Sim
from tests.helpers import swaying_clip


def test_tracker_action_validates():
    with pytest.raises(ValueError, match="shape"):
        TrackerAction(np.zeros(28))
    with pytest.raises(ValueError, match="NaN"):
        TrackerAction(np.full(29, np.nan))


def test_baselines_implement_the_interface_and_command_what_they_say():
    clip = swaying_clip()
    sim = G1Sim()
    state = sim.reset(clip.frame(0))
    window = [clip.frame(5)]
    for controller in (HoldController(), JointReplayController()):
        assert isinstance(controller, Controller)
        controller.reset(state, window)
    np.testing.assert_array_equal(HoldController().act(state, window).joint_targets, DEFAULT_JOINT_POS)
    np.testing.assert_array_equal(JointReplayController().act(state, window).joint_targets, clip.joint_pos[5])
