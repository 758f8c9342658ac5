"""Pose files: a folder of 4x4 matrices, NDI Track CSV, PLUS metafiles; malformed rows."""

from __future__ import annotations

import numpy as np
import pytest

from rcmcal.tracking.pose_files import read_poses
from rcmcal.tracking.poses import TrackingError, series_of
from tests.tracking.synthetic import pivot_poses, write_matrix_folder, write_ndi_csv, write_plus

POSES = pivot_poses(12, noise_mm=0.05)


def test_a_folder_of_matrices_reads_in_natural_order(tmp_path):
    folder = write_matrix_folder(tmp_path / "m", POSES)
    (folder / "notes.md").write_text("not a pose")
    series = read_poses([folder])
    assert len(series) == 12 and series.skipped == 0
    assert np.allclose(series.matrices, POSES, atol=1e-8)
    assert series.labels[2].endswith("pose_2.txt") and series.labels[10].endswith("pose_10.txt")


def test_the_three_formats_give_the_same_poses(tmp_path):
    folder = read_poses([write_matrix_folder(tmp_path / "m", POSES)])
    ndi = read_poses([write_ndi_csv(tmp_path / "t.csv", POSES)])
    plus = read_poses([write_plus(tmp_path / "t.seq.mha", POSES)])
    for series in (ndi, plus):
        assert np.allclose(series.matrices, folder.matrices, atol=1e-7)
    assert ndi.times_s[1] == pytest.approx(0.0167) and plus.times_s[2] == pytest.approx(0.04)


def test_untracked_frames_are_skipped_and_counted(tmp_path):
    ndi = read_poses([write_ndi_csv(tmp_path / "t.csv", POSES, missing=(3, 7))])
    plus = read_poses([write_plus(tmp_path / "t.mha", POSES, invalid=(0, 1, 2))])
    assert (len(ndi), ndi.skipped) == (10, 2) and (len(plus), plus.skipped) == (9, 3)


def test_a_csv_without_header_is_time_translation_quaternion(tmp_path):
    rows = []
    for k, pose in enumerate(POSES):
        from tests.tracking.synthetic import quaternion

        rows.append(",".join(str(v) for v in (k * 0.1, *pose[:3, 3], *quaternion(pose[:3, :3]))))
    path = tmp_path / "plain.csv"
    path.write_text("\n".join(rows) + "\n")
    assert np.allclose(read_poses([path]).matrices, POSES, atol=1e-9)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (
            lambda p: p.write_text("1 0 0 0\n0 1 0 0\n0 0 1 x\n0 0 0 1\n"),
            r"m\.txt: line 3: expected numbers",
        ),
        (
            lambda p: p.write_text("1 0 0 0\n0 1 0 0\n0 0 1\n0 0 0 1\n"),
            r"m\.txt: line 3: expected 4 numbers",
        ),
        (
            lambda p: p.write_text("2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"),
            r"m\.txt: the rotation block is not a rotation",
        ),
        (lambda p: p.write_text("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 1\n"), r"m\.txt: the last row"),
        (lambda p: p.write_text("1 0 0 0\n0 1 0 0\n"), r"m\.txt: expected 4 rows"),
        (lambda p: p.write_bytes(b"\xff\xfe\x00"), r"not UTF-8 text"),
    ],
)
def test_a_malformed_matrix_file_names_file_and_line(tmp_path, make, message):
    path = tmp_path / "m.txt"
    make(path)
    with pytest.raises(TrackingError, match=message):
        read_poses([path])


def test_a_malformed_csv_row_names_file_and_line(tmp_path):
    path = write_ndi_csv(tmp_path / "t.csv", POSES)
    lines = path.read_text().splitlines()
    lines[4] = lines[4].replace("OK,", "OK,abc", 1)
    path.write_text("\n".join(lines))
    with pytest.raises(TrackingError, match=r"t\.csv: line 5: expected numbers"):
        read_poses([path])
    lines[4] = "needle,3,0.05,OK,0.5,0.5,0.5,0.9,1,2,3,0"
    path.write_text("\n".join(lines))
    with pytest.raises(TrackingError, match=r"t\.csv: line 5: the quaternion has norm"):
        read_poses([path])


def test_a_plus_file_with_several_tools_needs_a_name(tmp_path):
    text = write_plus(tmp_path / "a.mha", POSES[:4], tool="Stylus").read_bytes()
    other = write_plus(tmp_path / "b.mha", POSES[4:8], tool="Reference").read_bytes()
    both = tmp_path / "both.mha"
    both.write_bytes(text.split(b"ElementDataFile")[0] + other)
    with pytest.raises(TrackingError, match="several tools .Reference, Stylus."):
        read_poses([both])
    assert np.allclose(read_poses([both], "Stylus").matrices, POSES[:4], atol=1e-8)
    with pytest.raises(TrackingError, match="no tool 'Pointer'"):
        read_poses([both], "Pointer")


def test_a_malformed_plus_transform_names_its_line(tmp_path):
    path = write_plus(tmp_path / "t.mha", POSES[:3])
    path.write_bytes(path.read_bytes().replace(b"Transform = ", b"Transform = 7 ", 1))
    with pytest.raises(TrackingError, match=r"t\.mha: line \d+ \(frame \d\): expected 16 numbers"):
        read_poses([path])


def test_not_a_pose_file(tmp_path):
    (tmp_path / "x.png").write_bytes(b"png")
    with pytest.raises(TrackingError, match="not a pose file"):
        read_poses([tmp_path / "x.png"])
    with pytest.raises(TrackingError, match="no such pose file"):
        read_poses([tmp_path / "missing"])
    with pytest.raises(TrackingError, match="no pose files"):
        read_poses([tmp_path])


def test_in_memory_poses_are_checked():
    bad = POSES[:3].copy()
    bad[1, :3, :3] *= 1.01
    with pytest.raises(TrackingError, match="pose 1: the rotation block"):
        series_of(bad)
