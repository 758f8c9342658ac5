"""Recording tracker poses (:mod:`rcmcal.tracking.record`): the CSV reads back as it was
written, a tracker without a clock gets the maneuver's times, none tracked is refused."""

from __future__ import annotations

import numpy as np
import pytest

from rcmcal.contracts import PoseSeries, TrackerDriverBase, TrackingError
from rcmcal.tracking.pose_files import read_poses
from rcmcal.tracking.record import pose_csv, quaternions, record_for, write_pose_csv
from tests.tracking.synthetic import pivot_poses


def test_the_pose_csv_reads_back_as_written(tmp_path):
    matrices = pivot_poses(300, noise_mm=0.2, seed=3)
    times = np.linspace(0.0, 5.0, len(matrices))
    path = tmp_path / "poses.csv"
    write_pose_csv(path, PoseSeries(matrices, times, ["p"] * len(matrices)), 'needle, "23G"')
    header, first = path.read_text().splitlines()[:2]
    assert header == "Tool,Frame,Time_s,State,Tx,Ty,Tz,Q0,Qx,Qy,Qz"
    assert first.startswith("needle_ _23G_,0,0.000000,OK,")  # one unquoted field
    back = read_poses([path])
    assert len(back) == len(matrices) and back.skipped == 0
    assert np.abs(back.matrices - matrices).max() < 1e-5  # mm, and the rotations' entries
    assert np.allclose(back.times_s, times, atol=1e-6)


def test_quaternions_are_unit_with_w_first_and_non_negative():
    angle = np.radians(200.0)  # beyond 180 deg: w < 0 unless flipped
    rotation = np.array(
        [[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]]
    )
    q = quaternions(rotation[None])[0]
    assert q[0] >= 0 and np.isclose(np.linalg.norm(q), 1.0)
    assert np.allclose(abs(q[3]), abs(np.sin(angle / 2)))  # about z


class _Fake(TrackerDriverBase):
    """A tracker that returns ``count`` poses without times, and counts its calls."""

    def __init__(self, count: int) -> None:
        self.count, self.calls = count, []

    def open(self):
        self.calls.append("open")

    def close(self):
        self.calls.append("close")

    def start(self):
        self.calls.append("start")

    def stop(self):
        self.calls.append("stop")

    def poses(self):
        matrices = pivot_poses(max(self.count, 1))[: self.count]
        return PoseSeries(matrices, np.full(self.count, np.nan), ["f"] * self.count, 7)


class _Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now

    def sleep(self, seconds):
        self.now += seconds


def test_recording_for_a_duration_spreads_it_over_the_poses():
    tracker, clock = _Fake(11), _Clock()
    poses = record_for(tracker, 2.0, sleep=clock.sleep, clock=clock)
    assert tracker.calls == ["start", "stop"]
    assert clock.now == pytest.approx(102.0)
    assert np.allclose(poses.times_s, np.linspace(0.0, 2.0, 11)) and poses.skipped == 7


def test_no_pose_tracked_or_no_duration_is_refused():
    clock = _Clock()
    with pytest.raises(TrackingError, match=r"tracked no pose \(7 frames not seen\)"):
        record_for(_Fake(0), 0.5, sleep=clock.sleep, clock=clock)
    for bad in (0.0, -1.0, float("nan"), 1e9):
        with pytest.raises(TrackingError, match="duration"):
            record_for(_Fake(3), bad, sleep=clock.sleep, clock=clock)


def test_the_csv_of_no_poses_is_only_its_header():
    text = pose_csv(PoseSeries(np.empty((0, 4, 4)), np.empty(0), []), "t")
    assert text.count("\n") == 1
