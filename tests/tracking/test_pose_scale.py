"""Pose files at scale: the vectorised CSV reader agrees with the row-by-row one, a file over the
limit is refused before it is parsed, non-physical translations are refused, RANSAC and the
bootstrap in blocks give the figures of the whole (issue 36; figures: benchmarks/pose_files.py)."""

from __future__ import annotations

import time

import numpy as np
import pytest

import rcmcal.files
import rcmcal.tracking.pose_csv as pose_csv
import rcmcal.tracking.pose_files as pose_files
import rcmcal.tracking.poses as poses_module
from rcmcal.geometry.estimate import bootstrap_std
from rcmcal.tracking.pivot import pivot_calibration
from rcmcal.tracking.pose_files import read_poses
from rcmcal.tracking.poses import MAX_TRANSLATION_MM, RowLabels, TrackingError, series_of
from tests.tracking.synthetic import pivot_poses, write_ndi_csv, write_plus

POSES = pivot_poses(400, noise_mm=0.05)


def _mixed_csv(tmp_path):
    """An export with untracked rows of both kinds (a status, empty cells) and CRLF lines."""
    path = write_ndi_csv(tmp_path / "t.csv", POSES, missing=tuple(range(5, 400, 37)))
    lines = path.read_text().splitlines()
    lines[10] = lines[10].replace(",OK,", ",Partially Out of Volume,")
    lines[11] = lines[11].replace(",OK,", ", ok ,")
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode())
    return path


def test_the_vectorised_reader_gives_the_row_by_row_poses(tmp_path, monkeypatch):
    path = _mixed_csv(tmp_path)
    monkeypatch.setattr(pose_csv, "CHUNK_BYTES", 4096)  # several chunks
    fast = read_poses([path])
    calls = []
    monkeypatch.setattr(pose_csv, "_fast", lambda *a: calls.append(1))  # always the reference
    slow = read_poses([path])
    assert calls, "the reference reader was not used"
    assert len(fast) == len(slow) == 400 - 11 - 1 and fast.skipped == slow.skipped == 12
    assert np.abs(fast.matrices - slow.matrices).max() < 1e-12  # a rounding apart
    assert np.array_equal(fast.times_s, slow.times_s)
    assert list(fast.labels) == list(slow.labels) and fast.labels[3].endswith("t.csv:5")


def test_the_vectorised_plus_reader_gives_the_line_by_line_poses(tmp_path, monkeypatch):
    import rcmcal.tracking.pose_plus as pose_plus

    stylus = write_plus(tmp_path / "a.mha", POSES[:60], invalid=(3, 9), tool="Stylus")
    other = write_plus(tmp_path / "b.mha", POSES[60:90], tool="Reference").read_bytes()
    both = tmp_path / "both.mha"  # frames 0-29 stamped twice: the line-by-line reader decides
    both.write_bytes(stylus.read_bytes().split(b"ElementDataFile")[0] + other)
    real = pose_plus.read_plus_bytes
    for path, vectorised in ((stylus, True), (both, False)):
        fast = read_poses([path], "Stylus")
        calls: list = []
        monkeypatch.setattr(
            pose_files, "read_plus_bytes", lambda *a, seen=calls: seen.append(real(*a))
        )
        slow = read_poses([path], "Stylus")
        monkeypatch.undo()
        assert (calls[0] is not None) == vectorised
        assert (len(fast), fast.skipped) == (len(slow), slow.skipped) == (58, 2)
        assert np.abs(fast.matrices - slow.matrices).max() == 0.0
        assert np.array_equal(fast.times_s, slow.times_s, equal_nan=True)
        assert list(fast.labels) == list(slow.labels) and "(frame 4)" in fast.labels[3]


def test_a_bad_row_deep_in_a_large_file_is_named_by_its_line(tmp_path, monkeypatch):
    path = write_ndi_csv(tmp_path / "t.csv", POSES)
    lines = path.read_text().splitlines()
    lines[300] = lines[300].replace(",OK,", ",OK,abc", 1)
    path.write_text("\n".join(lines) + "\n")
    monkeypatch.setattr(pose_csv, "CHUNK_BYTES", 4096)
    with pytest.raises(TrackingError, match=r"t\.csv: line 301: expected numbers"):
        read_poses([path])


def test_a_file_over_the_size_limit_is_refused_before_it_is_read(tmp_path, monkeypatch):
    path = tmp_path / "huge.csv"
    with path.open("wb") as out:  # sparse: no disk, no time
        out.truncate(pose_files.MAX_FILE_BYTES + 1)

    def never(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        raise AssertionError("the file was read")

    monkeypatch.setattr(pose_files, "read_file_bytes", never)
    started = time.monotonic()
    with pytest.raises(TrackingError, match=r"huge\.csv is 256 MiB, larger than 256 MiB"):
        read_poses([path])
    assert time.monotonic() - started < 2.0


def test_a_file_of_more_lines_than_poses_is_refused_before_it_is_parsed(tmp_path, monkeypatch):
    monkeypatch.setattr(pose_csv, "MAX_POSES", 10)
    monkeypatch.setattr(pose_files, "MAX_POSES", 10)
    path = tmp_path / "many.csv"
    path.write_text("0,1,2,3,1,0,0,0\n" * 12)
    monkeypatch.setattr(pose_csv, "_fast", lambda *a: pytest.fail("parsed"))
    with pytest.raises(TrackingError, match=r"many\.csv: 12 lines: more than 10 poses"):
        read_poses([path])
    plus = write_plus(tmp_path / "many.mha", POSES[:11])
    with pytest.raises(TrackingError, match=r"many\.mha: 11 transforms: more than 10 poses"):
        read_poses([plus])


def test_a_plus_header_over_its_limit_is_refused_before_it_is_parsed(tmp_path, monkeypatch):
    plus = write_plus(tmp_path / "long.mha", POSES[:50])
    monkeypatch.setattr(pose_files, "MAX_PLUS_BYTES", 4096)
    monkeypatch.setattr(pose_files, "read_plus_bytes", lambda *a: pytest.fail("parsed"))
    with pytest.raises(TrackingError, match=r"long\.mha: its header is 0 MiB, larger than 0 MiB"):
        read_poses([plus])


@pytest.mark.parametrize("value", ["1e300", "20000.5", "-1e12"])
def test_a_translation_beyond_the_trackers_reach_is_refused(tmp_path, value):
    matrix = tmp_path / "far.txt"
    matrix.write_text(f"1 0 0 {value}\n0 1 0 0\n0 0 1 0\n0 0 0 1\n")
    with pytest.raises(TrackingError, match=rf"far\.txt: .*beyond {MAX_TRANSLATION_MM:g} mm"):
        read_poses([matrix])
    path = write_ndi_csv(tmp_path / "far.csv", POSES[:20])
    lines = path.read_text().splitlines()
    cells = lines[7].split(",")
    cells[8] = value
    lines[7] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(TrackingError, match=rf"far\.csv:8: .*beyond {MAX_TRANSLATION_MM:g} mm"):
        read_poses([path])
    far = POSES[:5].copy()
    far[2, 0, 3] = float(value)
    with pytest.raises(TrackingError, match="pose 2: the translation"):
        series_of(far)


def test_row_labels_index_and_subset_without_strings():
    labels = RowLabels("f.csv:", np.array([2, 3, 7]))
    assert labels[2] == "f.csv:7" and list(labels) == ["f.csv:2", "f.csv:3", "f.csv:7"]
    assert list(labels[np.array([0, 2])]) == ["f.csv:2", "f.csv:7"]
    framed = RowLabels("f.mha: line ", np.array([9]), np.array([4]))
    assert framed[0] == "f.mha: line 9 (frame 4)"


def test_ransac_in_blocks_and_on_a_subset_finds_the_same_inliers(monkeypatch):
    poses = pivot_poses(300, noise_mm=0.1, seed=3)
    poses[::7, :3, 3] += 15.0
    whole = pivot_calibration(series_of(poses), "ransac")
    monkeypatch.setattr("rcmcal.tracking.pivot_ransac.RANSAC_BLOCK", 17)
    blocks = pivot_calibration(series_of(poses), "ransac")
    monkeypatch.setattr("rcmcal.tracking.pivot_ransac.RANSAC_SCORE_POSES", 50)  # ranked on a subset
    ranked = pivot_calibration(series_of(poses), "ransac")
    assert whole.used.sum() == 300 - 43
    for other in (blocks, ranked):
        assert np.array_equal(whole.used, other.used)
        assert np.allclose(whole.tip_in_marker_mm, other.tip_in_marker_mm)


def test_the_m_out_of_n_bootstrap_gives_the_spread_of_the_whole():
    rng = np.random.default_rng(1)
    n = 4000
    angles = np.radians(np.linspace(-6, 6, n))
    directions = np.stack([np.sin(angles), -np.cos(angles)], axis=1)
    shoulders = -20.0 * directions + rng.normal(0.0, 0.05, (n, 2))
    full = bootstrap_std(shoulders, directions, 35.0, samples=100)
    part = bootstrap_std(shoulders, directions, 35.0, samples=100, max_resample=500)
    assert np.allclose(part, full, rtol=0.35) and full[0] > 0


def test_the_reader_keeps_the_files_modules_bounded_reader(tmp_path, monkeypatch):
    """The pose file still goes through rcmcal's one reader (regular files only)."""
    seen = []
    real = rcmcal.files.read_file_bytes
    monkeypatch.setattr(pose_files, "read_file_bytes", lambda *a: seen.append(a) or real(*a))
    read_poses([write_ndi_csv(tmp_path / "t.csv", POSES[:10])])
    assert seen and seen[0][3] == pose_files.MAX_FILE_BYTES
    assert poses_module.MAX_POSES == 1_000_000
