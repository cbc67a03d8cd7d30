"""The omniclone_g1 observation/action layout, action validation and the GR00T modality file."""

import numpy as np
import pytest
import torch

from omniclone.collect.layout import (
    ACTION_NAMES,
    GROUPS,
    STATE_DIM,
    STATE_NAMES,
    ActionError,
    command_from_vector,
    default_command,
    modality,
    parse_action,
)
from omniclone.embodiment import JOINT_NAMES
from omniclone.embodiment.hands import HAND_JOINT_NAMES, closure_to_register, register_to_closure


def test_state_layout_is_the_papers():
    assert STATE_DIM == 29 + 12 + 4 + 2 == len(STATE_NAMES) == len(set(STATE_NAMES))
    assert ACTION_NAMES == STATE_NAMES
    assert STATE_NAMES[:29] == tuple(f"{n}.pos" for n in JOINT_NAMES)
    assert STATE_NAMES[29:41] == tuple(f"{n}.pos" for n in HAND_JOINT_NAMES)
    assert STATE_NAMES[41:45] == ("waist.qw", "waist.qx", "waist.qy", "waist.qz")
    assert STATE_NAMES[45:] == ("head_yaw_joint.pos", "head_pitch_joint.pos")


def test_groups_cover_the_vector_once_and_name_the_right_joints():
    covered = np.zeros(STATE_DIM, int)
    for start, end in GROUPS.values():
        covered[start:end] += 1
    assert (covered == 1).all()
    s, e = GROUPS["left_arm"]
    assert all(n.startswith("left_") and ("shoulder" in n or "elbow" in n or "wrist" in n) for n in STATE_NAMES[s:e])
    s, e = GROUPS["waist"]
    assert [n.split("_")[1] for n in STATE_NAMES[s:e]] == ["yaw", "roll", "pitch"]
    m = modality()
    assert m["state"]["waist_orientation"]["rotation_type"] == "quaternion"
    assert m["video"]["ego_view"]["original_key"] == "observation.images.head"
    assert m["annotation"]["human.task_description"]["original_key"] == "task_index"
    assert m["action"]["head"] == {"start": 45, "end": 47, "original_key": "action", "absolute": True}


def _action(**changes):
    a = default_command(0.3).to_dict()
    a.update(changes)
    return a


def test_parse_action_accepts_numbers_numpy_and_torch_scalars():
    a = _action()
    a["left_knee_joint.pos"] = np.float32(0.5)
    a["head_yaw_joint.pos"] = torch.tensor(0.25)
    a["right_hand_index.pos"] = np.array([0.75])
    c = parse_action(a)
    assert c.joint_pos[JOINT_NAMES.index("left_knee_joint")] == pytest.approx(0.5)
    assert c.head_pos[0] == pytest.approx(0.25)
    assert c.hand_pos[HAND_JOINT_NAMES.index("right_hand_index")] == pytest.approx(0.75)
    np.testing.assert_allclose(command_from_vector(c.to_vector()).to_vector(), c.to_vector())


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda a: a.pop("left_knee_joint.pos"), "missing 1 key"),
        (lambda a: a.update({"gripper.pos": 0.0}), "unknown key"),
        (lambda a: a.update({"waist_yaw_joint.pos": float("nan")}), "non-finite"),
        (lambda a: a.update({"waist_yaw_joint.pos": float("inf")}), "non-finite"),
        (lambda a: a.update({"waist.qw": "up"}), "expected a number"),
        (lambda a: a.update({"waist.qw": 3.0}), "unit quaternion"),
    ],
)
def test_malformed_actions_fail_clearly(mutate, message):
    a = _action()
    mutate(a)
    with pytest.raises(ActionError, match=message):
        parse_action(a)


def test_quaternion_is_normalised_and_canonical():
    a = _action(**{"waist.qw": -1.01, "waist.qx": 0.0, "waist.qy": 0.0, "waist.qz": 0.0})
    q = parse_action(a).waist_quat
    np.testing.assert_allclose(q, [1.0, 0.0, 0.0, 0.0])


def test_hand_register_round_trip():
    closure = np.linspace(0, 1, 12)
    reg = closure_to_register(closure)
    assert reg[0] == 1000 and reg[-1] == 0
    np.testing.assert_allclose(register_to_closure(reg), closure, atol=1e-3)
