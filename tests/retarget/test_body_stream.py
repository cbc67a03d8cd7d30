"""The live body-pose stream: round trip, validation of every field, and feeding the streaming retargeter."""

import numpy as np
import pytest

from omniclone.retarget import KEYPOINTS, BodyStreamError, StreamingRetargeter, decode_body_pose, encode_body_pose
from omniclone.retarget.body_stream import MAGIC, VERSION


def _pose(rng):
    return rng.normal(scale=0.5, size=(len(KEYPOINTS), 3)) + np.array([0.0, 0.0, 1.0])


def test_round_trip_with_and_without_orientations(rng):
    pos = _pose(rng)
    valid = np.ones(len(KEYPOINTS), bool)
    valid[3] = False
    pos[3] = np.nan  # untracked joints may hold anything
    quat = rng.normal(size=(len(KEYPOINTS), 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    for ori in (None, quat):
        data = encode_body_pose(pos, 12.5, seq=7, valid=valid, orientations=ori)
        assert len(data) == 24 + 12 * 16 + (0 if ori is None else 16 * 16)
        pkt = decode_body_pose(data)
        assert pkt.seq == 7 and pkt.timestamp == 12.5 and pkt.joint_names == KEYPOINTS
        np.testing.assert_array_equal(pkt.valid, valid)
        np.testing.assert_allclose(pkt.positions[valid], pos[valid], atol=1e-6)
        if ori is not None:
            np.testing.assert_allclose(pkt.orientations[valid], quat[valid], atol=1e-6)


@pytest.mark.parametrize(
    "mutate,field",
    [
        (lambda b: b"XXXX" + b[4:], "magic"),
        (lambda b: b[:4] + bytes([VERSION + 1]) + b[5:], "version"),
        (lambda b: b[:6] + bytes([9]) + b[7:], "joint_set"),
        (lambda b: b[:7] + bytes([15]) + b[8:], "joint_count"),
        (lambda b: b[:5] + bytes([0x80]) + b[6:], "flags"),
        (lambda b: b[:-4], "length"),
        (lambda b: b[:10], "length"),
        (lambda b: b[:20] + (0xFFFFFFFF).to_bytes(4, "little") + b[24:], "valid"),
        (lambda b: b[:24] + np.float32(np.nan).tobytes() + b[28:], "positions"),
        (lambda b: b[:24] + np.float32(1e6).tobytes() + b[28:], "positions"),
        (lambda b: b[:12] + np.float64(np.inf).tobytes() + b[20:], "timestamp"),
    ],
)
def test_malformed_packets_name_the_field(rng, mutate, field):
    data = encode_body_pose(_pose(rng), 1.0)
    assert data[:4] == MAGIC
    with pytest.raises(BodyStreamError, match=f"^body pose packet: {field}:"):
        decode_body_pose(mutate(data))


def test_non_unit_orientation_is_refused(rng):
    quat = np.tile([2.0, 0.0, 0.0, 0.0], (len(KEYPOINTS), 1))
    with pytest.raises(BodyStreamError, match="orientations"):
        decode_body_pose(encode_body_pose(_pose(rng), 0.0, orientations=quat))


def test_encoder_validates_its_input(rng):
    with pytest.raises(BodyStreamError, match=r"positions: shape \(3, 3\)"):
        encode_body_pose(np.zeros((3, 3)), 0.0)
    bad = _pose(rng)
    bad[0] = np.nan
    with pytest.raises(BodyStreamError, match="marked valid"):
        encode_body_pose(bad, 0.0)


def test_stream_drives_the_retargeter(shared_data):
    from omniclone.retarget import load_human_motion

    human = load_human_motion(shared_data / "bvh" / "01_01.bvh")[1:60]
    k = human.keypoints()
    live = StreamingRetargeter()
    refs = []
    for i in range(len(k)):
        valid = np.ones(len(KEYPOINTS), bool)
        if i == 30:
            valid[KEYPOINTS.index("left_wrist")] = False  # tracker lost the hand for one instant
        pkt = decode_body_pose(encode_body_pose(np.where(valid[:, None], k[i], np.nan), i / 120, seq=i, valid=valid))
        refs.append(live.push(pkt.to_human_frame(), pkt.timestamp))
    assert live.skeleton.name == "canonical" and live.stats.frames == len(k) and live.stats.held_keypoints == 1
    assert all(np.all(np.isfinite(r.joint_pos)) for r in refs)
