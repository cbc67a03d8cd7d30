"""BVH reading (any rig, rotation orders, position channels, units, up axis), skeleton maps, npz joint arrays."""

import warnings

import numpy as np
import pytest

from omniclone.motion.validate import MotionFormatError, MotionWarning
from omniclone.retarget import KEYPOINTS, detect_skeleton, load_human_motion
from omniclone.retarget.bvh import read_bvh
from omniclone.retarget.skeleton import KP

CHAIN_BVH = """HIERARCHY
ROOT Hips
{{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition {root_order}
  JOINT Arm
  {{
    OFFSET 0 {arm_len} 0
    CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
    End Site
    {{
      OFFSET 0 0 {hand_len}
    }}
  }}
}}
MOTION
Frames: {frames}
Frame Time: 0.02
{rows}
"""


def _chain(tmp_path, root_order, root_rot, arm_pos, frames_header=None):
    rows = f"1 2 3 {' '.join(str(v) for v in root_rot)} {' '.join(str(v) for v in arm_pos)} 0 0 0"
    text = CHAIN_BVH.format(root_order=root_order, arm_len=10, hand_len=5, frames=frames_header or 1, rows=rows)
    path = tmp_path / "chain.bvh"
    path.write_text(text)
    return path


def test_rotation_order_is_applied_in_channel_order(tmp_path):
    # Zrotation 90 then Xrotation 90 (R = Rz Rx): the arm (local +y, moved by its position channels) and hand (+z)
    path = _chain(tmp_path, "Zrotation Yrotation Xrotation", (90, 0, 90), (0, 4, 0))
    pos, _ = read_bvh(path).forward_kinematics()
    Rz = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    Rx = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0.0]])
    R = Rz @ Rx
    np.testing.assert_allclose(pos[0, 0], [1, 2, 3])
    # position channels of a non-root joint replace its OFFSET (4 instead of 10)
    np.testing.assert_allclose(pos[0, 1], np.array([1, 2, 3]) + R @ [0, 4, 0], atol=1e-9)
    np.testing.assert_allclose(pos[0, 2], pos[0, 1] + R @ [0, 0, 5], atol=1e-9)
    # another order gives another pose
    other, _ = read_bvh(_chain(tmp_path, "Xrotation Yrotation Zrotation", (90, 0, 90), (0, 4, 0))).forward_kinematics()
    assert np.abs(other[0, 1] - pos[0, 1]).max() > 1.0


def test_frame_count_mismatch_warns_and_reads_all_rows(tmp_path):
    path = _chain(tmp_path, "Zrotation Yrotation Xrotation", (0, 0, 0), (0, 10, 0), frames_header=3)
    with pytest.warns(MotionWarning, match="header says 3 frames but the file holds 1"):
        bvh = read_bvh(path)
    assert bvh.num_frames == 1


def test_malformed_rows_name_the_line(tmp_path):
    path = _chain(tmp_path, "Zrotation Yrotation Xrotation", (0, 0, 0), (0, 10, 0))
    path.write_text(path.read_text().rstrip() + "\n1 2 3\n")
    with pytest.raises(MotionFormatError, match=r"line 20: 3 values \(expected 12 channel values"):
        read_bvh(path)
    path.write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 2 Xposition Wrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0\n")
    with pytest.raises(MotionFormatError, match="unknown channels"):
        read_bvh(path)


def test_cmu_clip_loads_in_metres_z_up(shared_data):
    human = load_human_motion(shared_data / "bvh" / "01_01.bvh")
    assert human.skeleton.name == "cmu" and human.meta["units"] == "cmu"
    assert human.fps == 120.0 and human.num_frames == 2752 and len(human.joint_names) == 38
    k = human.keypoints()
    assert np.all(k[:, KP["head"], 2] > k[:, KP["left_hip"], 2])  # z up in every frame
    ankle = k[0, KP["left_ankle"], 2]
    assert 0.03 < ankle < 0.12  # ankle above the floor, metres
    assert 1.4 < human.standing_height() < 1.9
    assert human.leading_reference_frames() == 1  # CMU files open with a T-pose, then cut to the motion


def test_boxing_clip_biovision_rig_in_cm_with_extra_frame(shared_data):
    with pytest.warns(MotionWarning, match="3069 frames but the file holds 3070"):
        human = load_human_motion(shared_data / "bvh" / "Boxing_Toes.bvh")
    assert human.skeleton.name == "biovision" and human.meta["units"] == "cm" and human.num_frames == 3070
    assert 1.5 < human.standing_height() < 1.9


CMU_NAMES = ["Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RHipJoint", "RightUpLeg", "RightLeg", "RightFoot",
             "RightToeBase", "LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
             "LeftFingerBase", "LThumb", "RightShoulder", "RightArm", "RightForeArm", "RightHand", "RightFingerBase", "RThumb"]
LAFAN_NAMES = ["Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToe", "RightUpLeg", "RightLeg", "RightFoot", "RightToe", "Spine", "Spine1",
               "Spine2", "Neck", "Head", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "RightShoulder", "RightArm", "RightForeArm", "RightHand"]
MIXAMO_NAMES = ["mixamorig:" + n for n in ["Hips", "Spine", "Spine1", "Spine2", "Neck", "Head", "HeadTop_End", "LeftShoulder", "LeftArm",
                "LeftForeArm", "LeftHand", "RightShoulder", "RightArm", "RightForeArm", "RightHand", "LeftUpLeg", "LeftLeg", "LeftFoot",
                "LeftToeBase", "LeftToe_End", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase", "RightToe_End"]]
BIOVISION_NAMES = ["Hips", "Ab", "Chest", "Neck", "Head", "LeftCollar", "LeftShoulder", "LeftElbow", "LeftWrist", "RightCollar", "RightShoulder",
                   "RightElbow", "RightWrist", "LeftHip", "LeftKnee", "LeftAnkle", "LeftToes", "RightHip", "RightKnee", "RightAnkle", "RightToes"]


@pytest.mark.parametrize("names,rig", [(CMU_NAMES, "cmu"), (LAFAN_NAMES, "lafan1"), (MIXAMO_NAMES, "mixamo"), (BIOVISION_NAMES, "biovision"), (list(KEYPOINTS), "canonical")])
def test_auto_detection_picks_the_rig(names, rig):
    skeleton = detect_skeleton(names)
    assert skeleton.name == rig
    idx = skeleton.keypoint_indices(names)
    assert np.all(idx >= 0)  # every key point, toes and head included, found
    assert names[idx[KP["left_shoulder"]]].endswith(("LeftArm", "LeftShoulder", "left_shoulder"))


def test_unknown_rig_is_a_clear_error():
    with pytest.raises(ValueError, match="no known skeleton fits"):
        detect_skeleton(["root", "spine", "arm"])


def test_positions_npz_in_cm_y_up(tmp_path, shared_data):
    human = load_human_motion(shared_data / "bvh" / "01_01.bvh")[:40]
    k = human.keypoints()
    y_up_cm = np.stack([k[..., 1], k[..., 2], k[..., 0]], axis=-1) * 100.0  # x_old=y_new..: z-up -> y-up, metres -> cm
    np.savez(tmp_path / "joints.npz", positions=y_up_cm, joint_names=np.array(KEYPOINTS), fps=np.array(120.0))
    back = load_human_motion(tmp_path / "joints.npz")
    assert back.skeleton.name == "canonical" and back.meta["units"] == "cm"
    np.testing.assert_allclose(back.keypoints(), k, atol=1e-9)
    np.savez(tmp_path / "bad.npz", positions=y_up_cm[:, :5], joint_names=np.array(KEYPOINTS), fps=np.array(120.0))
    with pytest.raises(MotionFormatError, match=r"positions: shape \(40, 5, 3\)"):
        load_human_motion(tmp_path / "bad.npz")
