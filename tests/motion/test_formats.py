"""Readers and writers: round trips in every format, and clear errors on bad files."""

import pickle
import warnings
import zipfile

import numpy as np
import pytest

from omniclone import rotations as rot
from omniclone.embodiment import joint_limits
from omniclone.motion import MotionFormatError, MotionWarning, detect_format, load_motion, save_motion
from omniclone.motion.formats import lafan_csv
from tests.helpers import swaying_clip


@pytest.mark.parametrize("name,fmt", [("m.csv", "lafan_csv"), ("m.npz", "omniclone_npz"), ("m.mjlab.npz", "mjlab_npz"), ("m.pkl", "gmr_pkl")])
def test_round_trip(tmp_path, name, fmt):
    clip = swaying_clip(seconds=1.0, fps=30.0)
    path = save_motion(clip, tmp_path / name)
    assert detect_format(path) == fmt
    back = load_motion(path)
    assert back.fps == pytest.approx(30.0)
    atol = 1e-5 if fmt in ("lafan_csv", "mjlab_npz") else 1e-12  # text with 6 decimals; mjlab stores float32
    np.testing.assert_allclose(back.joint_pos, clip.joint_pos, atol=atol)
    np.testing.assert_allclose(back.root_pos, clip.root_pos, atol=atol)
    assert rot.quat_error_angle(back.root_quat, clip.root_quat).max() < 10 * atol
    assert back.meta["format"] == fmt


def test_mjlab_npz_has_the_layout_mjlab_reads(tmp_path):
    clip = swaying_clip(seconds=1.0, fps=50.0)
    path = save_motion(clip, tmp_path / "m.mjlab.npz")
    with np.load(path) as data:
        assert set(data.files) == {"fps", "joint_pos", "joint_vel", "body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w"}
        assert data["body_pos_w"].shape == (clip.num_frames, 30, 3)
        np.testing.assert_allclose(data["body_pos_w"], clip.body_pos, atol=1e-6)
        assert float(data["fps"][0]) == 50.0


def test_load_resamples_to_requested_rate(tmp_path):
    path = save_motion(swaying_clip(seconds=2.0, fps=30.0), tmp_path / "m.csv")
    clip = load_motion(path, fps=50)
    assert clip.fps == 50 and clip.num_frames == 101
    assert load_motion(path, source_fps=60).duration == pytest.approx(1.0)


def _csv(tmp_path, rows, name="bad.csv"):
    path = tmp_path / name
    path.write_text("\n".join(",".join(f"{v:.6f}" for v in row) for row in rows) + "\n")
    return path


def _good_rows(n=5):
    clip = swaying_clip(seconds=(n - 1) / 30, fps=30.0)
    return np.concatenate([clip.root_pos, rot.wxyz_to_xyzw(clip.root_quat), clip.joint_pos], axis=1)


def test_csv_wrong_column_count_names_the_row(tmp_path):
    rows = _good_rows().tolist()
    rows[2] = rows[2][:30]
    with pytest.raises(MotionFormatError, match=r"bad\.csv: row 3: 30 columns \(expected 36"):
        load_motion(_csv(tmp_path, rows))


def test_csv_truncated_last_row(tmp_path):
    path = _csv(tmp_path, _good_rows())
    path.write_bytes(path.read_bytes()[:-40])
    with pytest.raises(MotionFormatError, match="truncated last row"):
        load_motion(path)


def test_csv_nan_names_frame_and_column(tmp_path):
    rows = _good_rows()
    rows[3, 10] = np.nan
    path = tmp_path / "nan.csv"
    np.savetxt(path, rows, delimiter=",")
    with pytest.raises(MotionFormatError, match="non-finite value at frame 4, column 10"):
        load_motion(path)


def test_quaternions_close_to_unit_are_normalised_with_a_warning_and_far_ones_refused(tmp_path):
    rows = _good_rows()
    rows[:, 3:7] *= 1.03
    with pytest.warns(MotionWarning, match="normalised"):
        clip = load_motion(_csv(tmp_path, rows, "near.csv"))
    np.testing.assert_allclose(np.linalg.norm(clip.root_quat, axis=1), 1.0)
    rows[:, 3:7] *= 2.0
    with pytest.raises(MotionFormatError, match="norm 2.06"):
        load_motion(_csv(tmp_path, rows, "far.csv"))


def test_joint_limit_violations_reported_clamped_or_refused(tmp_path):
    rows = _good_rows()
    knee = 7 + 3
    rows[1, knee] = joint_limits().upper[3] + 0.2
    path = _csv(tmp_path, rows, "limits.csv")
    with pytest.warns(MotionWarning, match="left_knee_joint: 1 frames, up to 0.200 rad"):
        clip = load_motion(path)
    assert clip.meta["limit_violations"] == {"left_knee_joint": 1}
    clamped = load_motion(path, on_limit="clamp")
    assert clamped.joint_pos[1, 3] == pytest.approx(joint_limits().upper[3])
    with pytest.raises(MotionFormatError, match="outside the joint limits"):
        load_motion(path, on_limit="error")


def test_empty_and_missing_files(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(MotionFormatError, match="empty"):
        load_motion(empty)
    with pytest.raises(MotionFormatError, match="does not exist"):
        load_motion(tmp_path / "nope.npz")
    blank = tmp_path / "blank.csv"
    blank.write_text("\n\n")
    with pytest.raises(MotionFormatError, match="the file is empty"):
        lafan_csv.read(blank)


def test_truncated_npz(tmp_path):
    path = save_motion(swaying_clip(), tmp_path / "m.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(MotionFormatError, match="npz"):
        load_motion(path)


def test_fps_must_be_positive(tmp_path):
    path = save_motion(swaying_clip(), tmp_path / "m.mjlab.npz")
    with np.load(path) as data:
        arrays = dict(data)
    arrays["fps"] = np.array([0.0])
    np.savez(path, **arrays)
    with pytest.raises(MotionFormatError, match="fps: got 0.0"):
        load_motion(path)


def test_npz_of_unknown_layout(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, a=np.zeros(3))
    with pytest.raises(MotionFormatError, match="keys"):
        load_motion(path)


def test_gmr_pickle_refuses_code(tmp_path):
    class Exploit:
        def __reduce__(self):
            return (print, ("pwned",))

    path = tmp_path / "evil.pkl"
    path.write_bytes(pickle.dumps({"fps": 30, "x": Exploit()}))
    with pytest.raises(MotionFormatError, match="refusing to load builtins.print"):
        load_motion(path)


def test_gmr_pickle_missing_keys(tmp_path):
    path = tmp_path / "partial.pkl"
    path.write_bytes(pickle.dumps({"fps": 30, "root_pos": np.zeros((3, 3))}))
    with pytest.raises(MotionFormatError, match=r"missing \['root_rot', 'dof_pos'\]"):
        load_motion(path)


def test_unknown_output_name(tmp_path):
    with pytest.raises(ValueError, match="cannot tell the output format"):
        save_motion(swaying_clip(), tmp_path / "m.bvh")
    assert zipfile.is_zipfile(save_motion(swaying_clip(), tmp_path / "x" / "deep.npz"))


def test_clean_files_raise_no_warnings(tmp_path):
    path = save_motion(swaying_clip(), tmp_path / "m.csv")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_motion(path)
